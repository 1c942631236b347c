"""The demonstrator: a human body model driven through scripted motions, seen by a noisy tracker.

The body is a kinematic tree of the parts in :data:`core.balance.tracks.PARTS` with adult segment
lengths (thigh 0.43 m, shank 0.42 m, upper arm 0.30 m, forearm 0.27 m, shoulders 0.38 m apart).
Each motion gives every part's rotation relative to its parent (rotations about the parent's
axes: x forward, y left, z up; R_y(+a) tips a hanging segment's lower end backwards) and the
pelvis tilt; the pelvis position follows from keeping the ankles where they are on the ground.
The tracker samples at 30 Hz and adds independent Gaussian noise to every part's position
(``position_noise`` [m]) and orientation (a random rotation of ``angle_noise`` [rad] per axis),
like a Kinect skeleton tracker's jitter.

Motions (the two of Section 4.2):

* ``boxing``: a guard stance with bent knees; right and left straight punches alternate every
  0.6 s with a torso twist towards the punching arm.
* ``waving_squat``: both arms held up sideways with the elbows bent, the forearms waving (humeral
  rotation, 1 Hz) while the person squats (knee up to about 1.25 rad, 4 s period) and leans the
  trunk forward to stay balanced.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from core.balance.tracks import PARTS, SkeletonTracks
from core.errors import InvalidParameter

__all__ = ["MOTIONS", "TRACKER_FPS", "demonstrate", "body_poses"]

TRACKER_FPS = 30.0  # [Hz]
_PARENT = {"torso": "pelvis", "head": "torso", "l_upper_arm": "torso", "r_upper_arm": "torso",
           "l_lower_arm": "l_upper_arm", "r_lower_arm": "r_upper_arm", "l_upper_leg": "pelvis",
           "r_upper_leg": "pelvis", "l_lower_leg": "l_upper_leg", "r_lower_leg": "r_upper_leg"}
_OFFSET = {"torso": (0, 0, 0.10), "head": (0, 0, 0.50), "l_upper_arm": (0, 0.19, 0.42),
           "r_upper_arm": (0, -0.19, 0.42), "l_lower_arm": (0, 0, -0.30),
           "r_lower_arm": (0, 0, -0.30), "l_upper_leg": (0, 0.09, -0.05),
           "r_upper_leg": (0, -0.09, -0.05), "l_lower_leg": (0, 0, -0.43),
           "r_lower_leg": (0, 0, -0.43)}
_SHANK = 0.42  # [m] knee to ankle
_ANKLE_HEIGHT = 0.08  # [m] above the floor
Pose = dict[str, Rotation]


def _ry(a: float) -> Rotation:
    return Rotation.from_rotvec([0.0, a, 0.0])


def _rx(a: float) -> Rotation:
    return Rotation.from_rotvec([a, 0.0, 0.0])


def _rz(a: float) -> Rotation:
    return Rotation.from_rotvec([0.0, 0.0, a])


def _bump(phase: float, center: float, width: float) -> float:
    d = (phase - center + 0.5) % 1.0 - 0.5
    return float(np.exp(-(d / width) ** 2))


def _legs(pose: Pose, thigh: float, shank: float, pelvis_tilt: float) -> None:
    """Thigh and shank pitches in the world [rad] (negative thigh: knee forward)."""
    for s in "lr":
        pose[f"{s}_upper_leg"] = _ry(-pelvis_tilt + thigh)
        pose[f"{s}_lower_leg"] = _ry(shank - thigh)


def _boxing(t: float) -> tuple[Rotation, Pose]:
    phase = t / 1.2
    punch = {"r": _bump(phase, 0.25, 0.09), "l": _bump(phase, 0.75, 0.09)}
    pose: Pose = {"torso": _rz(0.35 * (punch["l"] - punch["r"])), "head": _rz(0.0)}
    for s, sign in (("l", 1.0), ("r", -1.0)):
        p = punch[s]
        pose[f"{s}_upper_arm"] = _ry(-0.7 - 0.85 * p) * _rx(sign * (0.25 - 0.15 * p))
        pose[f"{s}_lower_arm"] = _ry(-1.7 + 1.5 * p)
    _legs(pose, thigh=-0.35, shank=0.2, pelvis_tilt=0.08)
    return _ry(0.08), pose


def _waving_squat(t: float) -> tuple[Rotation, Pose]:
    depth = 0.5 * (1.0 - np.cos(2 * np.pi * t / 4.0))
    wave = 0.45 * np.sin(2 * np.pi * t / 1.0)
    tilt = 0.30 * depth
    pose: Pose = {"torso": _ry(0.15 * depth), "head": _ry(-0.1 * depth)}
    for s, sign in (("l", 1.0), ("r", -1.0)):
        pose[f"{s}_upper_arm"] = _rx(sign * 1.3) * _rz(sign * (np.pi / 2 + wave))
        pose[f"{s}_lower_arm"] = _ry(-1.5)
    _legs(pose, thigh=-0.05 - 0.85 * depth, shank=0.05 + 0.4 * depth, pelvis_tilt=tilt)
    return _ry(tilt), pose


MOTIONS: dict[str, tuple[Callable[[float], tuple[Rotation, Pose]], float]] = {
    "boxing": (_boxing, 7.2),
    "waving_squat": (_waving_squat, 8.0),
}
"""Motion name -> (pose function of time [s], duration [s])."""


def body_poses(pelvis: Rotation, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """World positions (P, 3) [m] and rotation matrices (P, 3, 3) of ``PARTS``, ankles grounded.

    Args:
        pelvis: pelvis orientation in the world.
        pose: each non-root part's rotation relative to its parent.
    """
    rot, pos = {"pelvis": pelvis}, {"pelvis": np.zeros(3)}
    for part in PARTS[1:]:
        parent = _PARENT[part]
        rot[part] = rot[parent] * pose[part]
        pos[part] = pos[parent] + rot[parent].apply(_OFFSET[part])
    ankles = [pos[f"{s}_lower_leg"] + rot[f"{s}_lower_leg"].apply((0, 0, -_SHANK)) for s in "lr"]
    mid = np.mean(ankles, axis=0)
    shift = np.array([-mid[0], -mid[1], _ANKLE_HEIGHT - mid[2]])
    positions = np.array([pos[p] + shift for p in PARTS])
    return positions, np.array([rot[p].as_matrix() for p in PARTS])


def demonstrate(motion: str, rng: np.random.Generator, position_noise: float = 0.01,
                angle_noise: float = 0.035, fps: float = TRACKER_FPS) -> SkeletonTracks:
    """Tracks of the demonstrator performing ``motion``, as a noisy 30 Hz tracker reports them.

    Args:
        motion: one of :data:`MOTIONS`.
        rng: random generator for the tracker noise.
        position_noise: standard deviation of the position noise [m].
        angle_noise: standard deviation of the orientation noise per axis [rad].
        fps: tracker rate [Hz].

    Raises:
        InvalidParameter: unknown motion, negative noise or non-positive fps.
    """
    if motion not in MOTIONS:
        raise InvalidParameter(f"motion {motion!r} is not one of {sorted(MOTIONS)}")
    if position_noise < 0 or angle_noise < 0 or fps <= 0:
        raise InvalidParameter(f"noise ({position_noise}, {angle_noise}) must be >= 0 and "
                               f"fps {fps} > 0")
    script, duration = MOTIONS[motion]
    times = np.arange(int(round(duration * fps)) + 1) / fps
    frames = [body_poses(*script(float(t))) for t in times]
    pos = np.array([f[0] for f in frames])
    mats = np.array([f[1] for f in frames])
    pos = pos + rng.normal(0.0, position_noise, pos.shape)
    noise = Rotation.from_rotvec(rng.normal(0.0, angle_noise, (mats.size // 9, 3)))
    rots = noise * Rotation.from_matrix(mats.reshape(-1, 3, 3))
    quat = np.roll(rots.as_quat(), 1, axis=-1).reshape(len(times), len(PARTS), 4)
    return SkeletonTracks(fps, PARTS, pos, quat, motion)
