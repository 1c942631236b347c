"""Zero moment point, centre of pressure and the support polygon, Eqs. (55)-(57) and (67).

Notation: the ground is the plane z = z_ground; points on it are (x, y) [m] in the world frame.
The most stable point (MSP) is the centre of the support polygon (Section 3.1.1); ``d(MSP)``
is the largest distance from the MSP to the polygon's boundary (Section 3.1.2).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import solve_banded

from core.errors import InvalidData, InvalidParameter, ShapeMismatch

__all__ = [
    "GRAVITY",
    "pendulum_zmp",
    "pendulum_inverse",
    "center_of_pressure",
    "support_polygon",
    "polygon_center",
    "polygon_radius",
    "inside_polygon",
    "distance_outside",
    "project_to_polygon",
    "LOADED_FORCE",
    "support_in_force",
]

LOADED_FORCE = 2.0  # [N] a sole sensor above this force is in contact

GRAVITY = 9.81  # [m / s^2]


def pendulum_zmp(com: np.ndarray, com_acc: np.ndarray, z_ground: float = 0.0,
                 gravity: float = GRAVITY) -> np.ndarray:
    """The inverted-pendulum ZMP, Eqs. (55)-(57).

    x_ZMP = x_CoG - x''_CoG / omega^2 with omega^2 = (z''_CoG + g) / (z_CoG - z_ZMP), same for y.

    Args:
        com: CoG positions (T, 3) [m].
        com_acc: CoG accelerations (T, 3) [m / s^2].
        z_ground: height of the ground, z_ZMP [m].
        gravity: g [m / s^2], > 0.

    Returns:
        ZMP (T, 2) [m]. Rows where omega^2 <= 0 (the CoG falls at least as fast as gravity, or is
        below the ground) have no ZMP and are NaN.

    Raises:
        ShapeMismatch: the arrays are not both (T, 3).
        InvalidParameter: gravity <= 0.
    """
    com, com_acc = np.asarray(com, dtype=float), np.asarray(com_acc, dtype=float)
    if com.ndim != 2 or com.shape[1] != 3 or com_acc.shape != com.shape:
        raise ShapeMismatch(f"com {com.shape} and com_acc {com_acc.shape} must both be (T, 3)")
    if gravity <= 0:
        raise InvalidParameter(f"gravity {gravity} m/s^2 must be > 0")
    height = com[:, 2] - z_ground
    vertical = com_acc[:, 2] + gravity
    valid = (height > 0) & (vertical > 0)
    omega2 = np.where(valid, vertical, 1.0) / np.where(valid, height, 1.0)
    zmp = com[:, :2] - com_acc[:, :2] / omega2[:, None]
    zmp[~valid] = np.nan
    return zmp


def pendulum_inverse(zmp: np.ndarray, period: float, rate: float) -> np.ndarray:
    """The CoG path whose inverted-pendulum ZMP is ``zmp``: solves x - T^2 x'' = zmp.

    Eqs. (55)-(57) with the CoG at a constant height z (z'' = 0) read x_ZMP = x - T^2 x'',
    T^2 = z / g. For a known ZMP path the CoG path follows by inverting this operator over the
    whole path (non-causally, as a preview controller does); here exactly in its discrete form
    x_k - T^2 (x_{k+1} - 2 x_k + x_{k-1}) / dt^2 = zmp_k with x = 0 just beyond both ends.
    Its response to a constant is the constant (away from the ends); to a sinusoid of angular
    frequency w it is the sinusoid divided by 1 + (w T)^2: no amplification of noise.

    Args:
        zmp: ZMP path (T, D) or (T,) [m], sampled at ``rate`` (offsets from any fixed point).
        period: T = sqrt(z_CoG / g) [s], > 0.
        rate: sample rate [Hz], > 0.

    Returns:
        CoG path, the shape of ``zmp`` [m].

    Raises:
        InvalidParameter: period or rate not positive.
        InvalidData: a non-finite ZMP sample.
    """
    if not (period > 0 and rate > 0):
        raise InvalidParameter(f"period {period} s and rate {rate} Hz must both be > 0")
    z = np.asarray(zmp, dtype=float)
    if not np.isfinite(z).all():
        raise InvalidData("the ZMP path has non-finite samples")
    a = (period * rate) ** 2
    bands = np.zeros((3, len(z)))
    bands[0, 1:], bands[1], bands[2, :-1] = -a, 1.0 + 2.0 * a, -a
    return solve_banded((1, 1), bands, z)


def center_of_pressure(points: np.ndarray, forces: np.ndarray, min_force: float = 1e-6
                       ) -> np.ndarray:
    """Centre of pressure from K pressure sensors, Eq. (67): sum_k x_k F_k / sum_k F_k.

    Args:
        points: sensor positions (..., K, 2 or 3) [m].
        forces: normal forces (..., K) [N], >= 0.
        min_force: total force [N] below which there is no contact; those CoPs are NaN.

    Returns:
        CoP (..., 2) [m] (x, y).

    Raises:
        ShapeMismatch: leading shapes differ.
        InvalidData: a negative force.
    """
    points, forces = np.asarray(points, dtype=float), np.asarray(forces, dtype=float)
    if points.shape[:-1] != forces.shape or points.shape[-1] not in (2, 3):
        raise ShapeMismatch(f"points {points.shape} must be forces {forces.shape} + (2 or 3,)")
    if np.any(forces < 0):
        raise InvalidData(f"sensor forces must be >= 0; smallest is {forces.min()} N")
    total = forces.sum(axis=-1)
    safe = np.where(total > min_force, total, 1.0)
    cop = (points[..., :2] * forces[..., None]).sum(axis=-2) / safe[..., None]
    cop[total <= min_force] = np.nan
    return cop


def support_polygon(points: np.ndarray) -> np.ndarray:
    """Convex hull of contact points on the ground (Andrew's monotone chain).

    Args:
        points: contact points (K, 2 or 3) [m]; z is ignored.

    Returns:
        Hull vertices (M, 2) [m], counter-clockwise, no repeated first vertex.

    Raises:
        InvalidData: fewer than 3 points, or all points on one line.
    """
    pts = np.asarray(points, dtype=float)
    if pts.ndim != 2 or pts.shape[1] not in (2, 3) or len(pts) < 3:
        raise InvalidData(f"support polygon needs >= 3 points (K, 2|3); got shape {pts.shape}")
    pts = np.unique(pts[:, :2], axis=0)
    lower, upper = _half_hull(pts), _half_hull(pts[::-1])
    hull = np.array(lower[:-1] + upper[:-1])
    if len(hull) < 3:
        raise InvalidData(f"the {len(pts)} contact points are collinear: no support area")
    return hull


def _half_hull(pts: np.ndarray) -> list[np.ndarray]:
    chain: list[np.ndarray] = []
    for p in pts:
        while len(chain) >= 2 and _cross(chain[-2], chain[-1], p) <= 0:
            chain.pop()
        chain.append(p)
    return chain


def _cross(o: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def polygon_center(polygon: np.ndarray) -> np.ndarray:
    """Area centroid (2,) [m] of a convex polygon (M, 2): the most stable point (MSP)."""
    poly = np.asarray(polygon, dtype=float)
    nxt = np.roll(poly, -1, axis=0)
    cross = poly[:, 0] * nxt[:, 1] - nxt[:, 0] * poly[:, 1]
    area = cross.sum() / 2.0
    if abs(area) < 1e-12:
        raise InvalidData("the support polygon has zero area")
    return ((poly + nxt) * cross[:, None]).sum(axis=0) / (6.0 * area)


def polygon_radius(polygon: np.ndarray) -> float:
    """d(MSP) [m]: the largest distance from the MSP to the polygon's boundary (a vertex)."""
    poly = np.asarray(polygon, dtype=float)
    return float(np.linalg.norm(poly - polygon_center(poly), axis=1).max())


def _edge_distances(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Signed distances (T, M) [m] of points to each edge's line, positive inside (ccw)."""
    poly = np.asarray(polygon, dtype=float)
    edges = np.roll(poly, -1, axis=0) - poly
    normals = np.stack([-edges[:, 1], edges[:, 0]], axis=1)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return np.einsum("tmk,mk->tm", points[:, None, :] - poly[None], normals)


def inside_polygon(points: np.ndarray, polygon: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Whether each point (T, 2) lies inside a convex ccw polygon (M, 2), shrunk by ``margin`` [m].

    NaN points (no ZMP) are outside.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))[:, :2]
    finite = np.isfinite(pts).all(axis=1)
    if finite.all():  # the common case, without the cost of np.errstate
        return np.asarray((_edge_distances(pts, polygon) >= margin).all(axis=1))
    with np.errstate(invalid="ignore"):
        inside = (_edge_distances(pts, polygon) >= margin).all(axis=1)
    return inside & finite


def distance_outside(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """How far (T,) [m] each point lies outside a convex polygon: 0 inside, inf for NaN points.

    Uses the largest violated edge line, a lower bound on the Euclidean distance that is exact
    when one edge is violated.
    """
    pts = np.atleast_2d(np.asarray(points, dtype=float))[:, :2]
    dist = np.maximum(-_edge_distances(np.nan_to_num(pts), polygon).min(axis=1), 0.0)
    return np.where(np.isfinite(pts).all(axis=1), dist, np.inf)


def project_to_polygon(point: np.ndarray, polygon: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """The point (2,) if inside the polygon shrunk by ``margin`` [m], else the nearest edge point.

    The polygon is shrunk by scaling it about its centre so that its vertices move in by
    ``margin``.
    """
    poly = np.asarray(polygon, dtype=float)
    p = np.asarray(point, dtype=float)[:2]
    center = polygon_center(poly)
    scale = 1.0 - margin / max(polygon_radius(poly), 1e-12)
    if scale <= 0:
        raise InvalidParameter(f"margin {margin} m is larger than the polygon (d(MSP) "
                               f"{polygon_radius(poly):.4f} m)")
    shrunk = center + scale * (poly - center)
    if inside_polygon(p[None], shrunk)[0]:
        return p.copy()
    starts, ends = shrunk, np.roll(shrunk, -1, axis=0)
    seg = ends - starts
    s = np.clip(((p - starts) * seg).sum(axis=1) / (seg * seg).sum(axis=1), 0.0, 1.0)
    candidates = starts + s[:, None] * seg
    return candidates[np.argmin(np.linalg.norm(candidates - p, axis=1))]


def support_in_force(points: np.ndarray, forces: np.ndarray, zmp: np.ndarray,
                     min_force: float = LOADED_FORCE) -> tuple[np.ndarray, np.ndarray]:
    """The ZMP against the support polygon in force at each sample, and that polygon's centre.

    The polygon in force is the convex hull of the sensors loaded above ``min_force``: both
    soles in double support, the stance sole when a foot is lifted, a sole's edge when it
    rolls. A sample with fewer than three loaded, non-collinear sensors has no polygon (its ZMP
    is outside, its centre NaN).

    Args:
        points: sensor positions (T, K, 2 or 3) [m].
        forces: their normal forces (T, K) [N].
        zmp: ZMP (T, 2) [m] (NaN: none).
        min_force: the least force of a loaded sensor [N].

    Returns:
        Whether each ZMP is inside (T,) and the polygons' centres, the MSP (T, 2) [m].

    Raises:
        ShapeMismatch: the shapes disagree.
    """
    points, forces = np.asarray(points, dtype=float), np.asarray(forces, dtype=float)
    zmp = np.asarray(zmp, dtype=float)
    if points.shape[:2] != forces.shape or zmp.shape != (len(forces), 2):
        raise ShapeMismatch(f"points {points.shape}, forces {forces.shape} and zmp {zmp.shape}"
                            " must be (T, K, 2|3), (T, K) and (T, 2)")
    inside = np.zeros(len(forces), dtype=bool)
    centre = np.full((len(forces), 2), np.nan)
    cache: dict[bytes, np.ndarray | None] = {}
    for k, (pts, f) in enumerate(zip(points, forces, strict=True)):
        loaded = pts[f > min_force, :2]
        key = np.round(loaded, 4).tobytes()
        if key not in cache:
            cache[key] = _hull_or_none(loaded)
        polygon = cache[key]
        if polygon is not None:
            inside[k] = bool(inside_polygon(zmp[k][None], polygon)[0])
            centre[k] = polygon_center(polygon)
    return inside, centre


def _hull_or_none(points: np.ndarray) -> np.ndarray | None:
    if len(points) < 3:
        return None
    try:
        polygon = support_polygon(points)
        polygon_center(polygon)
    except InvalidData:
        return None
    return polygon
