"""DeepMimic motion files: a 15-body humanoid's frames -> a :class:`SkeletonStream`.

A DeepMimic motion (``humanoid3d_*.txt``, shipped in ``pybullet_data/data/motions/``) is JSON,
``{"Loop": ..., "Frames": [[...44 numbers...], ...]}``. Each frame is

====== ===================================================================
index  value
====== ===================================================================
0      the frame's duration [s] (the time to the next frame; the last is 0)
1-3    root (pelvis) position [m], y up
4-7    root rotation, quaternion w, x, y, z
8-11   chest, 12-15 neck (rotations relative to the parent body, w, x, y, z)
16-19  right hip, 20 right knee [rad], 21-24 right ankle
25-28  right shoulder, 29 right elbow [rad]
30-33  left hip, 34 left knee [rad], 35-38 left ankle
39-42  left shoulder, 43 left elbow [rad]
====== ===================================================================

(the layout of ``pybullet_envs/deep_mimic/env/humanoid_pose_interpolator.py``). The knees and
elbows are hinges about the body's z axis; the other joints are ball joints. The bodies' offsets
are those of ``pybullet_data/humanoid/humanoid.urdf`` (:data:`URDF_OFFSETS`), which pybullet
loads at ``globalScaling=0.25``: scaled so, they are a 1.64 m person (thigh 0.42 m, shank
0.41 m, upper arm 0.27 m, pelvis 0.88 m above the soles when standing straight), in the same
metres as the files' root positions (a walking clip's soles stay at the floor).

The files' frame is y up, x forward, z to the person's right; the stream is turned into the
world frame (x forward, y left, z up) by :func:`core.motion.skeleton.z_up`. The bodies' rest
pose (every rotation the identity) is standing straight with the arms hanging: the calibration
pose of :mod:`core.balance.tracks`. So the stream's orientations (the world rotation of the body
each joint drives) are part orientations as the retargeter reads them: the identity at rest.

Derived points, not joints of the model: ``head`` is the head sphere's centre, ``l_toe`` and
``r_toe`` the front edge of the foot box's sole (its collision box, 0.18 m long at scale 0.25).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from core.errors import RecordingFormatError
from core.motion.skeleton import SkeletonStream, check_stream, z_up
from core.motion.text_file import read_text

__all__ = ["DEEPMIMIC_JOINTS", "DEEPMIMIC_SCALE", "FRAME_SIZE", "URDF_OFFSETS",
           "MAX_DEEPMIMIC_BYTES", "read_deepmimic", "parse_deepmimic", "deepmimic_fk"]

DEEPMIMIC_SCALE = 0.25
"""pybullet's ``globalScaling`` of humanoid.urdf in DeepMimic: URDF units -> metres."""

URDF_OFFSETS: dict[str, tuple[float, float, float]] = {
    "chest": (0.0, 0.944604, 0.0),           # root -> chest joint
    "neck": (0.0, 0.895576, 0.0),            # chest -> neck joint
    "right_hip": (0.0, 0.0, 0.339548),       # root -> hip joint
    "left_hip": (0.0, 0.0, -0.339548),
    "knee": (0.0, -1.686184, 0.0),           # hip -> knee
    "ankle": (0.0, -1.639480, 0.0),          # knee -> ankle
    "right_shoulder": (-0.0962, 0.974, 0.73244),  # chest -> shoulder
    "left_shoulder": (-0.0962, 0.974, -0.73244),
    "elbow": (0.0, -1.099152, 0.0),          # shoulder -> elbow
    "wrist": (0.0, -1.035788, 0.0),          # elbow -> wrist (a fixed joint)
    "head": (0.0, 0.7, 0.0),                 # neck -> the head sphere's centre
    "toe": (0.534, -0.2, 0.0),               # ankle -> front edge of the foot box's sole
}
"""Offsets in URDF units, y up, each in its parent body's frame (from humanoid.urdf)."""

DEEPMIMIC_JOINTS: tuple[str, ...] = (
    "pelvis", "spine", "neck", "head",
    "l_shoulder", "l_elbow", "l_wrist", "r_shoulder", "r_elbow", "r_wrist",
    "l_hip", "l_knee", "l_ankle", "l_toe", "r_hip", "r_knee", "r_ankle", "r_toe",
)
"""The stream's joints, in its order: the model's joints plus the derived head and toes."""

FRAME_SIZE = 44
MAX_DEEPMIMIC_BYTES = 64 * 1024**2
_QUAT = {"root": 4, "chest": 8, "neck": 12, "right_hip": 16, "right_ankle": 21,
         "right_shoulder": 25, "left_hip": 30, "left_ankle": 35, "left_shoulder": 39}
_NORM_RANGE = (0.5, 2.0)
"""Accepted quaternion norms: DeepMimic normalises its quaternions (the published clips are off
by up to 0.42, kick), so only a norm far from 1 (a wrong column layout) is refused."""
_HINGE = {"right_knee": 20, "right_elbow": 29, "left_knee": 34, "left_elbow": 43}


def read_deepmimic(path: str | os.PathLike[str], *, max_bytes: int = MAX_DEEPMIMIC_BYTES,
                   max_frames: int = 1_000_000, name: str | None = None) -> SkeletonStream:
    """Read a DeepMimic motion file into a skeleton stream (module docstring).

    The file's size is checked before it is read, so memory stays proportional to it.

    Args:
        path: the ``.txt`` (or ``.json``) motion file.
        max_bytes: the largest file accepted [bytes].
        max_frames: the most frames accepted.
        name: how the file is called in messages (default its file name).

    Returns:
        The stream: t (T,) [s] from the frames' own durations, positions (T, 18, 3) [m] z up,
        :data:`DEEPMIMIC_JOINTS`, orientations (T, 18, 4) w, x, y, z.

    Raises:
        RecordingFormatError: too large, not JSON, frames of the wrong length, durations that
            do not advance, NaN (naming the frame), or an invalid stream.
    """
    p = Path(path)
    where = name or p.name
    text = read_text(p, max_bytes, where)
    return parse_deepmimic(text, max_frames=max_frames, where=where)


def parse_deepmimic(text: str, *, max_frames: int = 1_000_000,
                    where: str = "motion") -> SkeletonStream:
    """Parse the text of a DeepMimic motion file (as :func:`read_deepmimic`).

    Raises:
        RecordingFormatError: as :func:`read_deepmimic`.
    """
    frames = _frames(text, max_frames, where)
    durations = frames[:, 0]
    bad = np.flatnonzero(durations[:-1] <= 0)
    if bad.size:
        raise RecordingFormatError(f"{where}: frame {int(bad[0])} has duration "
                                   f"{durations[bad[0]]}; durations before the last must be > 0")
    t = np.concatenate([[0.0], np.cumsum(durations[:-1])])
    positions, rotations = deepmimic_fk(frames)
    return check_stream(t, z_up(positions, "y"), DEEPMIMIC_JOINTS, _quat_z_up(rotations),
                        max_frames=max_frames, where=where)


def _frames(text: str, max_frames: int, where: str) -> NDArray[np.float64]:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise RecordingFormatError(f"{where}: not a DeepMimic motion (not JSON: {exc})") from exc
    except (ValueError, RecursionError) as exc:  # an integer of thousands of digits, nesting
        raise RecordingFormatError(f"{where}: not a DeepMimic motion (a number too long or "
                                   f"nesting too deep: {str(exc)[:80]})") from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("Frames"), list):
        raise RecordingFormatError(f"{where}: a DeepMimic motion is an object with a list "
                                   "'Frames'")
    raw = doc["Frames"]
    if not 2 <= len(raw) <= max_frames:
        raise RecordingFormatError(f"{where}: {len(raw)} frames; 2 to {max_frames} allowed")
    for k, row in enumerate(raw):
        if not isinstance(row, list) or len(row) != FRAME_SIZE or not all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in row):
            size = len(row) if isinstance(row, list) else type(row).__name__
            raise RecordingFormatError(f"{where}: frame {k} must be {FRAME_SIZE} numbers "
                                       f"(duration, root position, 13 rotations), got {size}")
    frames = np.asarray(raw, dtype=np.float64)
    bad = np.argwhere(~np.isfinite(frames))
    if bad.size:
        raise RecordingFormatError(f"{where}: frame {int(bad[0][0])} has NaN or inf at "
                                   f"value {int(bad[0][1])}")
    return frames


def _rot(frames: NDArray[np.float64], key: str) -> Rotation:
    i = _QUAT[key]
    q = frames[:, i:i + 4]
    norm = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero((norm < _NORM_RANGE[0]) | (norm > _NORM_RANGE[1]))
    if bad.size:
        k = int(bad[0])
        raise RecordingFormatError(f"the {key} rotation of frame {k} has norm {norm[k]:.3f}; "
                                   f"a quaternion's norm must be in {_NORM_RANGE} (it is then "
                                   "normalised)")
    return Rotation.from_quat(q / norm[:, None], scalar_first=True)


def _hinge(frames: NDArray[np.float64], key: str) -> Rotation:
    return Rotation.from_rotvec(frames[:, _HINGE[key], None] * np.array([0.0, 0.0, 1.0]))


def _offset(key: str) -> NDArray[np.float64]:
    return DEEPMIMIC_SCALE * np.asarray(URDF_OFFSETS[key])


def deepmimic_fk(frames: NDArray[np.float64]
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Forward kinematics of DeepMimic frames in the file's y-up frame.

    A body's world rotation is its parent's times its own (R = R_parent q); a joint's position
    is the parent joint's plus the parent's rotation of the offset (p = p_parent + R_parent o).

    Args:
        frames: (T, 44) frames (module docstring).

    Returns:
        positions (T, 18, 3) [m] and world rotations (T, 18, 4) w, x, y, z of the bodies the
        joints of :data:`DEEPMIMIC_JOINTS` drive, both y up.
    """
    p: dict[str, NDArray[np.float64]] = {"pelvis": frames[:, 1:4]}
    r: dict[str, Rotation] = {"pelvis": _rot(frames, "root")}

    def child(joint: str, parent: str, offset: str, rot: Rotation | None) -> None:
        p[joint] = p[parent] + r[parent].apply(_offset(offset))
        r[joint] = r[parent] if rot is None else r[parent] * rot

    child("spine", "pelvis", "chest", _rot(frames, "chest"))
    child("neck", "spine", "neck", _rot(frames, "neck"))
    child("head", "neck", "head", None)
    for s, side in (("l", "left"), ("r", "right")):
        child(f"{s}_shoulder", "spine", f"{side}_shoulder", _rot(frames, f"{side}_shoulder"))
        child(f"{s}_elbow", f"{s}_shoulder", "elbow", _hinge(frames, f"{side}_elbow"))
        child(f"{s}_wrist", f"{s}_elbow", "wrist", None)
        child(f"{s}_hip", "pelvis", f"{side}_hip", _rot(frames, f"{side}_hip"))
        child(f"{s}_knee", f"{s}_hip", "knee", _hinge(frames, f"{side}_knee"))
        child(f"{s}_ankle", f"{s}_knee", "ankle", _rot(frames, f"{side}_ankle"))
        child(f"{s}_toe", f"{s}_ankle", "toe", None)
    positions = np.stack([p[j] for j in DEEPMIMIC_JOINTS], axis=1)
    rotations = np.stack([r[j].as_quat(scalar_first=True) for j in DEEPMIMIC_JOINTS], axis=1)
    return positions, rotations


def _quat_z_up(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Quaternions (..., 4) w, x, y, z of y-up rotations as z-up ones: C R C^T (C of z_up)."""
    return np.concatenate([q[..., :1], z_up(q[..., 1:], "y")], axis=-1)
