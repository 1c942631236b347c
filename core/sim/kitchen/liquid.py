"""What a camera sees of poured milk: a thin stream from the spout and a pool in the bowl.

MuJoCo has no fluids: the milk is simulated as small spheres (their contacts are the ground
truth), which a camera would see as scattered drops, not as milk. The spheres are therefore
hidden from the camera (geom group 3) and the milk is drawn with visual-only geoms (no
collisions) placed before every rendered frame:

- the **stream**: a chain of :data:`STREAM_CAPSULES` capsules of radius :data:`STREAM_RADIUS`
  through the spout (while milk leaves it) and the drops still in flight, newest first; two
  successive points farther apart than :data:`STREAM_MAX_GAP` break the chain;
- the **pool**: a flat disc on the bowl's floor holding the landed drops' volume, at least
  :data:`POOL_MIN_DEPTH` deep (so it spreads from a small puddle to the bowl's inner radius).

The pure functions here compute the geoms' poses; :class:`core.sim.kitchen.scene.KitchenScene`
writes them into the model.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

__all__ = ["STREAM_CAPSULES", "STREAM_RADIUS", "STREAM_MAX_GAP", "POOL_MIN_DEPTH",
           "DROP_RADIUS", "capsule_chain", "pool_disc"]

STREAM_CAPSULES = 16
STREAM_RADIUS = 0.006  # [m] a stream 1.2 cm thick
STREAM_MAX_GAP = 0.06  # [m]
POOL_MIN_DEPTH = 0.002  # [m]
DROP_RADIUS = 0.0065  # [m] the simulated milk drop (mjcf)


def _z_to(direction: NDArray[np.float64]) -> NDArray[np.float64]:
    """Quaternion (4,) w, x, y, z turning the z axis onto the unit vector ``direction``."""
    z = np.array([0.0, 0.0, 1.0])
    c = float(np.dot(z, direction))
    if c < -1.0 + 1e-9:
        return np.array([0.0, 1.0, 0.0, 0.0])
    axis = np.cross(z, direction)
    q = np.array([1.0 + c, *axis])
    return q / np.linalg.norm(q)


def capsule_chain(points: NDArray[np.float64], max_gap: float = STREAM_MAX_GAP,
                  n_max: int = STREAM_CAPSULES) -> list[tuple[NDArray, NDArray, float]]:
    """Capsules joining successive points of a polyline: (centre (3,), quat (4,), half-length).

    Args:
        points: (N, 3) [m] the stream's points, from the spout down.
        max_gap: longest link drawn [m]; longer ones break the stream.
        n_max: most capsules (a longer polyline is thinned evenly, its ends kept).

    Returns:
        Up to ``n_max`` capsules (MuJoCo capsules lie along their local z axis).
    """
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if p.shape[0] > n_max + 1:
        p = p[np.unique(np.round(np.linspace(0, p.shape[0] - 1, n_max + 1)).astype(int))]
    out = []
    for a, b in zip(p[:-1], p[1:], strict=True):
        d = b - a
        length = float(np.linalg.norm(d))
        if length < 1e-6 or length > max_gap:
            continue
        out.append(((a + b) / 2, _z_to(d / length), length / 2))
    return out


def pool_disc(landed_xy: NDArray[np.float64], centre_xy: NDArray[np.float64], floor_z: float,
              inner_radius: float, drop_radius: float = DROP_RADIUS,
              min_depth: float = POOL_MIN_DEPTH) -> tuple[NDArray, float, float] | None:
    """The pool of the drops landed in a bowl: (centre (3,), radius, half-height), or None.

    The pool holds the drops' volume V = n 4/3 pi r^3 as a disc at least ``min_depth`` deep:
    radius min(inner_radius, sqrt(V / (pi min_depth))), depth V / (pi radius^2). Its centre is
    the landed drops' mean (x, y), kept so that the disc stays inside the bowl.

    Args:
        landed_xy: (M, 2) [m] the landed drops' positions (M = 0: no pool).
        centre_xy: (2,) [m] the bowl's centre.
        floor_z: [m] the height of the bowl's floor.
        inner_radius: [m] the bowl's inner radius.
        drop_radius: [m] one drop's radius.
        min_depth: [m] the thinnest pool.
    """
    xy = np.asarray(landed_xy, dtype=np.float64).reshape(-1, 2)
    if xy.shape[0] == 0:
        return None
    volume = xy.shape[0] * 4.0 / 3.0 * math.pi * drop_radius**3
    radius = min(inner_radius, math.sqrt(volume / (math.pi * min_depth)))
    depth = volume / (math.pi * radius**2)
    off = xy.mean(axis=0) - centre_xy
    room = inner_radius - radius
    n = float(np.linalg.norm(off))
    if n > room:
        off = off * (room / n) if n > 0 else off
    centre = np.array([centre_xy[0] + off[0], centre_xy[1] + off[1], floor_z + depth / 2])
    return centre, radius, depth / 2
