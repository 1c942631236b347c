"""A recorded 3-D scene: the objects' shapes once and every body's world pose at every frame.

``scene.npz`` (optional, written by the kitchen generator; any recorder may write it) holds
pure data, no MJCF: bodies ``body_names`` (B,), their world poses on the frame clock
``body_pos`` (T, B, 3) [m] and ``body_quat`` (T, B, 4) (unit quaternions w, x, y, z, world
frame z up), and the shapes fixed to them: ``geom_body`` (G,) index into the bodies,
``geom_type`` (G,) one of :data:`GEOM_TYPES`, ``geom_size`` (G, 3) [m] MuJoCo's sizes
(half-extents of a box; radius and half-length of a capsule or cylinder; radius of a sphere;
semi-axes of an ellipsoid; half-width and half-depth of a plane), ``geom_pos`` (G, 3) [m] and
``geom_quat`` (G, 4) the shape's pose in its body's frame, ``geom_rgba`` (G, 4) colours in [0, 1].
Frame k of the frame clock (time k / fps) shows body b at ``body_pos[k, b]``, ``body_quat[k, b]``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.errors import RecordingFormatError

__all__ = ["GEOM_TYPES", "SCENE_KEYS", "SceneTrack", "check_scene_arrays"]

GEOM_TYPES: tuple[str, ...] = ("plane", "sphere", "capsule", "ellipsoid", "cylinder", "box")
"""The shapes a scene track may hold (MuJoCo's primitive geoms; no meshes)."""
SCENE_KEYS: tuple[str, ...] = ("body_names", "body_pos", "body_quat", "geom_body", "geom_type",
                               "geom_size", "geom_pos", "geom_quat", "geom_rgba")
MAX_BODIES = 4096
MAX_GEOMS = 16384


@dataclass(frozen=True)
class SceneTrack:
    """Shapes of a scene and the world pose of each body at each frame (module docstring).

    Attributes:
        body_names: (B,) body names.
        body_pos: (T, B, 3) float32 world positions [m].
        body_quat: (T, B, 4) float32 world orientations, w, x, y, z.
        geom_body: (G,) int32 body index of each shape.
        geom_type: (G,) shape names, :data:`GEOM_TYPES`.
        geom_size: (G, 3) float32 MuJoCo sizes [m].
        geom_pos: (G, 3) float32 positions in the body frame [m].
        geom_quat: (G, 4) float32 orientations in the body frame, w, x, y, z.
        geom_rgba: (G, 4) float32 colours in [0, 1].
    """

    body_names: NDArray[np.str_]
    body_pos: NDArray[np.float32]
    body_quat: NDArray[np.float32]
    geom_body: NDArray[np.int32]
    geom_type: NDArray[np.str_]
    geom_size: NDArray[np.float32]
    geom_pos: NDArray[np.float32]
    geom_quat: NDArray[np.float32]
    geom_rgba: NDArray[np.float32]

    @property
    def frame_count(self) -> int:
        """T, the frames the poses cover."""
        return int(self.body_pos.shape[0])

    def pose(self, k: int, body: str) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
        """World position (3,) [m] and quaternion (4,) w, x, y, z of ``body`` at frame ``k``.

        Raises:
            KeyError: no such body.
        """
        names = [str(n) for n in self.body_names]
        b = names.index(body) if body in names else None
        if b is None:
            raise KeyError(f"body {body!r} is not in the scene track; bodies: {names}")
        return self.body_pos[k, b], self.body_quat[k, b]

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The arrays of ``scene.npz`` by key."""
        return {k: getattr(self, k) for k in SCENE_KEYS}

    @classmethod
    def from_arrays(cls, arrays: Mapping[str, np.ndarray]) -> SceneTrack:
        """The track of ``scene.npz``'s (checked) arrays."""
        f32 = lambda k: np.asarray(arrays[k], dtype=np.float32)  # noqa: E731
        return cls(np.asarray(arrays["body_names"]).astype(str), f32("body_pos"),
                   f32("body_quat"), np.asarray(arrays["geom_body"], dtype=np.int32),
                   np.asarray(arrays["geom_type"]).astype(str), f32("geom_size"),
                   f32("geom_pos"), f32("geom_quat"), f32("geom_rgba"))


def _fail(key: str, problem: str) -> RecordingFormatError:
    return RecordingFormatError(f"scene.npz[{key!r}]: {problem}")


def _shape(arrays: Mapping[str, np.ndarray], key: str, kinds: str,
           shape: tuple[int, ...]) -> None:
    a = arrays[key]
    if a.dtype.kind not in kinds or a.shape != shape:
        raise _fail(key, f"must be {shape} of kind {kinds!r}, got {a.shape} {a.dtype}")
    if a.dtype.kind == "f" and not np.isfinite(a).all():
        raise _fail(key, f"{int((~np.isfinite(a)).sum())} values are NaN or inf")


def check_scene_arrays(arrays: Mapping[str, np.ndarray], n_frames: int) -> None:
    """Check ``scene.npz``'s arrays (keys already checked) against T = ``n_frames``.

    Raises:
        RecordingFormatError: naming the array and the problem (shape, kind, NaN, an unknown
            shape type, a body index out of range, a quaternion far from unit length).
    """
    names, gtype = arrays["body_names"], arrays["geom_type"]
    if names.ndim != 1 or names.dtype.kind != "U" or not 1 <= names.shape[0] <= MAX_BODIES:
        raise _fail("body_names", f"must be (B,) names, 1 <= B <= {MAX_BODIES}, got "
                                  f"{names.shape} {names.dtype}")
    if gtype.ndim != 1 or gtype.dtype.kind != "U" or gtype.shape[0] > MAX_GEOMS:
        raise _fail("geom_type", f"must be (G,) names, G <= {MAX_GEOMS}, got {gtype.shape} "
                                 f"{gtype.dtype}")
    b, g = names.shape[0], gtype.shape[0]
    _shape(arrays, "body_pos", "f", (n_frames, b, 3))
    _shape(arrays, "body_quat", "f", (n_frames, b, 4))
    _shape(arrays, "geom_body", "iu", (g,))
    for key, width in (("geom_size", 3), ("geom_pos", 3), ("geom_quat", 4), ("geom_rgba", 4)):
        _shape(arrays, key, "f", (g, width))
    bad = sorted(set(gtype.tolist()) - set(GEOM_TYPES))
    if bad:
        raise _fail("geom_type", f"unknown shapes {bad}; allowed {GEOM_TYPES}")
    body = arrays["geom_body"]
    if g and (body.min() < 0 or body.max() >= b):
        raise _fail("geom_body", f"indices must be in [0, {b}), got [{body.min()}, {body.max()}]")
    for key in ("body_quat", "geom_quat"):
        norm = np.linalg.norm(arrays[key], axis=-1)
        if norm.size and np.abs(norm - 1.0).max() > 1e-3:
            worst = float(norm.flat[np.abs(norm - 1.0).argmax()])
            raise _fail(key, f"quaternions must have unit length, one has {worst:.4g}")
