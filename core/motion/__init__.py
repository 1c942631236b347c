"""Human motion: skeleton streams (joint positions over time) and what reads or builds them.

:mod:`~core.motion.skeleton` (the stream, canonical joints, checks); importers
(:mod:`~core.motion.deepmimic`, :mod:`~core.motion.bvh`, :mod:`~core.motion.positions` with
:mod:`~core.motion.joint_maps`, and :mod:`~core.motion.read` choosing among them by file);
:mod:`~core.motion.resample` (even times at a rate), :mod:`~core.motion.heading` (facing +x)
and :mod:`~core.motion.frames` (body-part frames for the retargeter). The embedded example
clips are :mod:`core.motion.examples` (not imported here: it writes recordings, through
:mod:`core.io`, which itself reads streams).

The names of :mod:`~core.motion.frames` are imported on first use: it builds
:class:`core.balance.tracks.SkeletonTracks`, and the balance package loads the robot's models,
which the recording format (:mod:`core.io`, a user of the skeleton stream) must not wait for.
"""

from typing import Any

from core.motion.bvh import parse_bvh, read_bvh
from core.motion.deepmimic import DEEPMIMIC_JOINTS, parse_deepmimic, read_deepmimic
from core.motion.heading import face_forward, heading
from core.motion.joint_maps import JOINT_MAPS, JointMap, apply_map, joint_map
from core.motion.positions import parse_positions_csv, read_positions_csv, read_positions_npy
from core.motion.resample import is_uniform, resample
from core.motion.skeleton import (
    JOINTS,
    MAX_JOINTS,
    MAX_RATE_HZ,
    REQUIRED_JOINTS,
    SkeletonStream,
    check_stream,
    z_up,
)

__all__ = ["JOINTS", "MAX_JOINTS", "MAX_RATE_HZ", "REQUIRED_JOINTS", "SkeletonStream",
           "check_stream", "z_up", "parse_bvh", "read_bvh", "DEEPMIMIC_JOINTS",
           "parse_deepmimic", "read_deepmimic", "face_forward", "heading", "JOINT_MAPS",
           "JointMap", "apply_map", "joint_map", "parse_positions_csv", "read_positions_csv",
           "read_positions_npy", "FOOT_PARTS", "body_frames", "part_matrices", "is_uniform",
           "resample"]

_FRAMES = ("FOOT_PARTS", "body_frames", "part_matrices")


def __getattr__(name: str) -> Any:
    """The names of :mod:`core.motion.frames`, imported on first use (module docstring)."""
    if name in _FRAMES:
        from core.motion import frames

        return getattr(frames, name)
    raise AttributeError(f"module 'core.motion' has no attribute {name!r}")
