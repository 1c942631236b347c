"""A person's motion as a recording: a skeleton stream on a frame clock of its own rate.

A motion capture (a BVH, a DeepMimic motion, joint positions) becomes a recording holding
``skeleton.npz`` and, as ``trajectory.npz``, the path of one joint (the pelvis by default: the
hips' middle when the skeleton names no pelvis), so that everything that reads a trajectory
(DMP and PSM training, the studio's plots) reads the motion too.

The frame clock: the stream's times are shifted to start at 0; the clock runs at ``fps`` if
given, else at the capture's own (median) rate rounded to 1 mHz. Frame k is at k / fps seconds
and holds the skeleton samples with t in [k / fps, (k + 1) / fps); ``frame_count`` =
floor(t_end fps + 0.01) + 1, so the last frame starts at (within a hundredth of a frame) or
before the last sample.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from core.errors import InvalidData
from core.io.format import Recording
from core.motion.skeleton import JOINTS, SkeletonStream

__all__ = ["motion_recording", "path_of"]

_FRAME_SLACK = 0.01
"""A sample this close (in frames) before a frame's start counts as at it: a clip sampled at its
own rate gets one frame per sample although its durations are rounded (1/60 s as 0.016666)."""


def path_of(stream: SkeletonStream, joint: str) -> np.ndarray:
    """The (T, 3) path [m] of ``joint``; ``"pelvis"`` is the hips' middle if not tracked.

    Raises:
        InvalidData: ``joint`` is not canonical or not in the stream.
    """
    if joint not in JOINTS:
        raise InvalidData(f"path joint {joint!r} must be one of {list(JOINTS)}")
    if joint == "pelvis" and not stream.has("pelvis") and stream.has("l_hip") and stream.has(
            "r_hip"):
        return 0.5 * (stream.joint("l_hip") + stream.joint("r_hip"))
    if not stream.has(joint):
        raise InvalidData(f"path joint {joint!r} is not in the skeleton; it has "
                          f"{list(stream.joints)}")
    return stream.joint(joint)


def motion_recording(stream: SkeletonStream, *, rec_id: str, task: str, fps: float | None = None,
                     path_joint: str = "pelvis", source: str = "uploaded",
                     extra: Mapping[str, Any] | None = None) -> Recording:
    """The recording of a motion capture (module docstring), not yet validated or written.

    Args:
        stream: the capture.
        rec_id: the recording's id.
        task: its task name.
        fps: the frame clock's rate [Hz]; None: the capture's own rate.
        path_joint: the joint whose path becomes the trajectory.
        source: ``"uploaded"`` or ``"generated"``.
        extra: free metadata (where the motion comes from).

    Raises:
        InvalidData: a rate out of (0, 1000] Hz or an unknown path joint.
    """
    rate = round(stream.rate, 3) if fps is None else float(fps)
    if not (np.isfinite(rate) and 0 < rate <= 1000):
        raise InvalidData(f"the frame rate {rate!r} must be in (0, 1000] Hz")
    t = stream.t - stream.t[0]
    frames = int(np.floor(t[-1] * rate + _FRAME_SLACK)) + 1
    shifted = SkeletonStream(t, stream.positions, stream.joints, stream.orientations)
    return Recording(id=rec_id, task=task, source=source, fps=rate, frame_count=frames,
                     t=t, position=path_of(stream, path_joint), skeleton=shifted,
                     extra={"path_joint": path_joint, "skeleton_rate_hz": stream.rate,
                            **dict(extra or {})})
