"""A person's motion as a skeleton stream: 3-D joint positions over time, named canonically.

Every importer (BVH, DeepMimic motion files, CSV/NPY of joint positions with a joint map)
produces a :class:`SkeletonStream`; everything downstream (body-part frames, retargeting, the
studio's skeleton view) reads only this. Conventions (DESIGN.md "Conventions"):

- ``t`` (T,) [s], strictly increasing, from the data's own rate (never assumed 30 Hz);
- ``positions`` (T, J, 3) [m] in a world frame with +z up (importers convert units and up
  axes), x forward where the source says so;
- ``joints`` (J,) names from :data:`JOINTS` (importers map their skeleton's names onto them);
- ``orientations`` (T, J, 4) unit quaternions w, x, y, z in the world frame, when the source
  has them (DeepMimic); position-only capture leaves them None. A joint's orientation is that
  of the segment it drives (the hip's is the thigh's), measured from the calibration pose of
  :mod:`core.balance.tracks` (standing straight, arms hanging, palms in): the identity there,
  so that :func:`core.motion.frames.body_frames` can take it as the part's orientation.

:data:`REQUIRED_JOINTS` are what whole-body imitation needs; a stream without one of them is
refused by :func:`check_stream` with a message naming it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import RecordingFormatError

__all__ = ["JOINTS", "REQUIRED_JOINTS", "MAX_JOINTS", "MAX_RATE_HZ", "LENGTH_UNITS",
           "UP_AXES", "SkeletonStream", "check_stream", "z_up", "unit_scale"]

JOINTS: tuple[str, ...] = (
    "pelvis", "spine", "chest", "neck", "head",
    "l_shoulder", "l_elbow", "l_wrist", "l_hand",
    "r_shoulder", "r_elbow", "r_wrist", "r_hand",
    "l_hip", "l_knee", "l_ankle", "l_toe",
    "r_hip", "r_knee", "r_ankle", "r_toe",
)
"""Canonical joint names (a joint is the centre of rotation between two segments)."""

REQUIRED_JOINTS: tuple[str, ...] = (
    "l_shoulder", "l_elbow", "l_wrist", "r_shoulder", "r_elbow", "r_wrist",
    "l_hip", "l_knee", "l_ankle", "r_hip", "r_knee", "r_ankle",
)
"""What whole-body imitation needs; pelvis and neck default to the hips' and shoulders' middles."""

MAX_JOINTS = 128
LENGTH_UNITS: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "inch": 0.0254}
"""Length units of imported positions -> metres per unit."""
UP_AXES: tuple[str, ...] = ("y", "z")
"""Up axes an importer accepts (:func:`z_up`)."""
MAX_RATE_HZ = 1000.0
_QUAT_TOLERANCE = 0.01


@dataclass(frozen=True)
class SkeletonStream:
    """Joint positions (and maybe orientations) of one person over time (module docstring).

    Attributes:
        t: (T,) sample times [s].
        positions: (T, J, 3) joint positions [m], world frame, +z up.
        joints: (J,) joint names from :data:`JOINTS`.
        orientations: (T, J, 4) unit quaternions w, x, y, z, or None.
    """

    t: NDArray[np.float64]
    positions: NDArray[np.float64]
    joints: tuple[str, ...]
    orientations: NDArray[np.float64] | None = None

    @property
    def frames(self) -> int:
        """T, the number of samples."""
        return int(self.t.shape[0])

    @property
    def rate(self) -> float:
        """The median sample rate [Hz]."""
        return float(1.0 / np.median(np.diff(self.t))) if self.frames > 1 else 0.0

    def has(self, name: str) -> bool:
        """Whether joint ``name`` is in the stream."""
        return name in self.joints

    def joint(self, name: str) -> NDArray[np.float64]:
        """(T, 3) positions of joint ``name`` [m].

        Raises:
            RecordingFormatError: the stream has no such joint (the message lists those it has).
        """
        if name not in self.joints:
            raise RecordingFormatError(f"the skeleton has no joint {name!r}; it has "
                                       f"{list(self.joints)}")
        return self.positions[:, self.joints.index(name)]


def check_stream(t: ArrayLike, positions: ArrayLike, joints: Sequence[str],
                 orientations: ArrayLike | None = None, *, max_frames: int = 1_000_000,
                 required: Sequence[str] = REQUIRED_JOINTS, where: str = "skeleton"
                 ) -> SkeletonStream:
    """Validate the parts of a skeleton stream and build it (quaternions renormalised).

    Args:
        t: (T,) sample times [s].
        positions: (T, J, 3) joint positions [m].
        joints: (J,) names.
        orientations: (T, J, 4) quaternions w, x, y, z, or None.
        max_frames: the most samples allowed.
        required: joints that must be present.
        where: how the stream is called in messages (a file name).

    Raises:
        RecordingFormatError: naming the problem: a missing or unknown joint, a NaN (with its
            sample and joint), times not increasing, a rate over :data:`MAX_RATE_HZ`, shapes.
    """
    names = _check_names(joints, required, where)
    t_arr = np.asarray(t, dtype=np.float64)
    if t_arr.ndim != 1 or not 2 <= t_arr.size <= max_frames:
        raise RecordingFormatError(f"{where}: t must be (T,) with 2 <= T <= {max_frames}, "
                                   f"got shape {t_arr.shape}")
    pos = np.asarray(positions, dtype=np.float64)
    if pos.shape != (t_arr.size, len(names), 3):
        raise RecordingFormatError(f"{where}: positions must be (T, J, 3) = "
                                   f"({t_arr.size}, {len(names)}, 3), got {pos.shape}")
    _check_finite(where, "t", t_arr[:, None, None], names)
    _check_finite(where, "positions", pos, names)
    _check_times(where, t_arr)
    quats = None if orientations is None else _check_quaternions(where, orientations, pos, names)
    return SkeletonStream(t_arr, pos, names, quats)


def _check_names(joints: Sequence[str], required: Sequence[str], where: str) -> tuple[str, ...]:
    names = tuple(joints)
    if not 1 <= len(names) <= MAX_JOINTS:
        raise RecordingFormatError(f"{where}: {len(names)} joints; 1 to {MAX_JOINTS} allowed")
    unknown = [n for n in names if n not in JOINTS]
    if unknown:
        raise RecordingFormatError(f"{where}: joints {unknown} are not canonical names; use "
                                   f"{list(JOINTS)} (a joint map translates other skeletons)")
    if len(set(names)) != len(names):
        raise RecordingFormatError(f"{where}: joint names repeat: {list(names)}")
    missing = [n for n in required if n not in names]
    if missing:
        raise RecordingFormatError(f"{where}: joint {missing[0]!r} is missing (needed: "
                                   f"{list(required)})")
    return names


def _check_finite(where: str, what: str, a: NDArray[np.float64], names: tuple[str, ...]) -> None:
    bad = np.argwhere(~np.isfinite(a))
    if bad.size:
        k, j = int(bad[0][0]), int(bad[0][1])
        joint = f", joint {names[j]!r}" if what != "t" else ""
        raise RecordingFormatError(f"{where}: {what} has NaN or inf at sample {k}{joint}")


def _check_times(where: str, t: NDArray[np.float64]) -> None:
    dt = np.diff(t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0])
        raise RecordingFormatError(f"{where}: t must increase; t[{k + 1}] = {t[k + 1]} after "
                                   f"t[{k}] = {t[k]}")
    rate = 1.0 / float(np.median(dt))
    if rate > MAX_RATE_HZ:
        raise RecordingFormatError(f"{where}: the sample rate {rate:.1f} Hz is over "
                                   f"{MAX_RATE_HZ:.0f} Hz")


def _check_quaternions(where: str, orientations: ArrayLike, pos: NDArray[np.float64],
                       names: tuple[str, ...]) -> NDArray[np.float64]:
    q = np.asarray(orientations, dtype=np.float64)
    if q.shape != (*pos.shape[:2], 4):
        raise RecordingFormatError(f"{where}: orientations must be (T, J, 4) = "
                                   f"({pos.shape[0]}, {pos.shape[1]}, 4), got {q.shape}")
    _check_finite(where, "orientations", q, names)
    norm = np.linalg.norm(q, axis=-1)
    if np.any(np.abs(norm - 1.0) > _QUAT_TOLERANCE):
        k, j = (int(v) for v in np.argwhere(np.abs(norm - 1.0) > _QUAT_TOLERANCE)[0])
        raise RecordingFormatError(f"{where}: the orientation at sample {k}, joint "
                                   f"{names[j]!r} is not a unit quaternion (norm {norm[k, j]:.3f})")
    return q / norm[..., None]


def z_up(points: ArrayLike, up_axis: str) -> NDArray[np.float64]:
    """Points (..., 3) from a frame with +y or +z up into the +z-up world frame.

    A y-up frame (x right or forward, y up, z towards the viewer; BVH, DeepMimic) is turned by
    +90 deg about x: (x, y, z) -> (x, -z, y), a proper rotation.

    Raises:
        RecordingFormatError: an up axis other than ``"y"`` or ``"z"``.
    """
    p = np.asarray(points, dtype=np.float64)
    if up_axis == "z":
        return p.copy()
    if up_axis == "y":
        return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)
    raise RecordingFormatError(f"up axis {up_axis!r} must be 'y' or 'z'")


def unit_scale(unit: str) -> float:
    """Metres per ``unit`` (one of :data:`LENGTH_UNITS`).

    Raises:
        RecordingFormatError: an unknown unit (the message lists the known ones).
    """
    if unit not in LENGTH_UNITS:
        raise RecordingFormatError(f"length unit {unit!r} must be one of {list(LENGTH_UNITS)}")
    return LENGTH_UNITS[unit]
