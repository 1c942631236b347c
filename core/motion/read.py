"""Any motion file -> a :class:`SkeletonStream`, by its kind: the uploads' one entry point.

- ``.bvh``: :func:`core.motion.bvh.read_bvh`; needs ``unit``;
- ``.txt``, ``.json``: :func:`core.motion.deepmimic.read_deepmimic` (DeepMimic motions);
- ``.csv``: :func:`core.motion.positions.read_positions_csv`; needs ``joint_map``;
- ``.npy``: :func:`core.motion.positions.read_positions_npy`; needs ``joint_map`` and ``rate``.

``up_axis`` defaults to the kind's usual one (y for BVH, z for positions; DeepMimic files are
always y up). Whatever a kind does not use must not be given (a ``joint_map`` for a DeepMimic
file is refused, not ignored). :class:`MotionOptions` holds what the person said about the file.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path, PurePosixPath

from core.errors import RecordingFormatError
from core.motion.bvh import MAX_BVH_BYTES, read_bvh
from core.motion.deepmimic import MAX_DEEPMIMIC_BYTES, read_deepmimic
from core.motion.positions import MAX_POSITIONS_BYTES, read_positions_csv, read_positions_npy
from core.motion.skeleton import REQUIRED_JOINTS, SkeletonStream

__all__ = ["MOTION_SUFFIXES", "MotionOptions", "motion_kind", "read_motion"]

MOTION_SUFFIXES: dict[str, str] = {".bvh": "bvh", ".txt": "deepmimic", ".json": "deepmimic",
                                   ".csv": "positions_csv", ".npy": "positions_npy"}
"""File suffix -> the kind of motion file."""
_USES = {"bvh": {"unit", "up_axis"}, "deepmimic": set(),
         "positions_csv": {"joint_map", "unit", "up_axis"},
         "positions_npy": {"joint_map", "unit", "up_axis", "rate"}}
_NEEDS = {"bvh": {"unit"}, "deepmimic": set(), "positions_csv": {"joint_map"},
          "positions_npy": {"joint_map", "rate"}}


@dataclass(frozen=True)
class MotionOptions:
    """What the person said about a motion file (None: not said).

    Attributes:
        joint_map: the joint map's name (CSV, NPY).
        unit: the length unit (BVH, CSV, NPY; m by default for CSV and NPY).
        up_axis: ``"y"`` or ``"z"``.
        rate: the sample rate [Hz] (NPY).
    """

    joint_map: str | None = None
    unit: str | None = None
    up_axis: str | None = None
    rate: float | None = None


def motion_kind(name: str) -> str | None:
    """The kind of motion file ``name`` is by its suffix, or None."""
    return MOTION_SUFFIXES.get(PurePosixPath(name).suffix.lower())


def read_motion(name: str, path: str | os.PathLike[str], options: MotionOptions, *,
                max_frames: int = 1_000_000, required: Sequence[str] = REQUIRED_JOINTS,
                max_bytes: int | None = None) -> SkeletonStream:
    """Read the motion file ``name`` lying at ``path`` (module docstring).

    Args:
        name: the file's name (its suffix gives its kind).
        path: where it is.
        options: the person's statements about it.
        max_frames: the most samples accepted.
        required: canonical joints that must be present.
        max_bytes: if given, the largest file accepted [bytes] below the kind's own cap
            (:data:`MAX_BVH_BYTES`, ...): a server's memory budget.

    Raises:
        RecordingFormatError: not a motion file, an option missing or not used by this kind,
            or the file's own problem (as its reader says).
    """
    kind = motion_kind(name)
    if kind is None:
        raise RecordingFormatError(f"{name}: not a motion file; motion files are "
                                   f"{', '.join(MOTION_SUFFIXES)}")
    given = {k for k in ("joint_map", "unit", "up_axis", "rate") if getattr(options, k) is not None}
    extra, missing = given - _USES[kind], _NEEDS[kind] - given
    if extra:
        raise RecordingFormatError(f"{name}: a {kind} file does not take {sorted(extra)}")
    if missing:
        raise RecordingFormatError(f"{name}: a {kind} file needs {sorted(missing)} "
                                   "(form fields joint_map, unit, up_axis, fps)")
    p, o = Path(path), options

    def cap(own: int) -> int:
        return own if max_bytes is None else min(own, max_bytes)

    if kind == "deepmimic":
        return read_deepmimic(p, max_bytes=cap(MAX_DEEPMIMIC_BYTES), max_frames=max_frames,
                              name=name)
    if kind == "bvh":
        return read_bvh(p, unit=str(o.unit), up_axis=o.up_axis or "y",
                        max_bytes=cap(MAX_BVH_BYTES), max_frames=max_frames, required=required,
                        name=name)
    jmap, unit, up = str(o.joint_map), o.unit or "m", o.up_axis or "z"
    if kind == "positions_csv":
        return read_positions_csv(p, joints=jmap, unit=unit, up_axis=up,
                                  max_bytes=cap(MAX_POSITIONS_BYTES), max_frames=max_frames,
                                  required=required, name=name)
    return read_positions_npy(p, joints=jmap, rate=float(o.rate or 0.0), unit=unit, up_axis=up,
                              max_bytes=cap(MAX_POSITIONS_BYTES), max_frames=max_frames,
                              required=required, name=name)
