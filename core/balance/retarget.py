"""Body-part rotations -> robot joint angles by Euler decomposition (Sections 3.1.1 and 4.2).

Each joint group (a hip, a knee, an ankle, the waist, a shoulder, an elbow) links a parent body
part to a child part through 1-3 hinge joints. The relative rotation of the child's robot link in
the parent's is R_rel(q) = A_0 R_a1(q_1) A_1 R_a2(q_2) A_2 R_a3(q_3) A_3, with the fixed
rotations A_k and axes a_k read from the robot model. When A_k (0 < k < n) is a rotation about
a_(k+1) it folds into an angle offset: R_a(k+1)(q_(k+1) + theta_k). This is the thesis's CB-i
shoulder trick, found here from the model: the G1's shoulder pitch axis sits in a frame tilted by
16 degrees about x, undone by the roll link's -16 degrees, so the shoulder's matrix is first
multiplied by the inverse pre-rotation, decomposed as Y-X-Z Euler angles, and the tilt is then
subtracted from the X (abduction) angle. The G1's hips are Y-X-Z (pitch, roll, yaw, with a
20 degree pitch pre-rotation), knees Y, ankles Y-X, waist Z, elbows Y-X. Groups with fewer than
3 joints are decomposed with the missing axes appended and those angles dropped.

Of the two Euler solutions, the one inside (or nearest to) the joint limits, with the dropped
angles of a 1- or 2-joint group nearest zero, is taken, then clipped to the limits (angles are
first shifted by 2 pi where that brings them inside). Robot link orientations are
R_link = R_part O_link, where O_link is the link's orientation at the calibration pose
(:data:`CALIBRATION`, the robot standing straight with the arms hanging) and R_part the tracked
part orientation (identity in the calibration pose). The soles are asked to stay level, turned
to the tracked feet's heading (the parts ``l_foot``/``r_foot`` of tracks built from a skeleton
stream) or, for tracks without feet, turned like the pelvis.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from scipy.signal import butter, lfilter, lfilter_zi
from scipy.spatial.transform import Rotation

from core.balance.tracks import SkeletonTracks
from core.errors import InvalidData, InvalidParameter, NotFound
from core.sim.humanoid import G1_JOINTS, Humanoid

__all__ = [
    "JointGroup", "Retargeter", "CALIBRATION", "decompose", "compose", "joint_groups",
    "smooth_joints",
]

CALIBRATION = {"l_elbow_pitch_joint": np.pi / 2, "r_elbow_pitch_joint": np.pi / 2}
"""Non-zero joints [rad] of the robot's calibration pose (forearms hanging down)."""

_LINK = {"pelvis": "pelvis", "torso": "torso_link", "l_upper_arm": "l_shoulder_yaw_link",
         "r_upper_arm": "r_shoulder_yaw_link", "l_lower_arm": "l_elbow_roll_link",
         "r_lower_arm": "r_elbow_roll_link", "l_upper_leg": "l_hip_yaw_link",
         "r_upper_leg": "r_hip_yaw_link", "l_lower_leg": "l_knee_link",
         "r_lower_leg": "r_knee_link", "l_foot": "l_ankle_roll_link",
         "r_foot": "r_ankle_roll_link"}
_PRY = ("pitch", "roll", "yaw")
_GROUPS = (
    ("pelvis", "torso", ("torso_joint",)),
    *[(f"{s}_{p}", f"{s}_{c}", tuple(f"{s}_{j}" for j in js)) for s in "lr" for p, c, js in (
        ("upper_arm", "lower_arm", ("elbow_pitch_joint", "elbow_roll_joint")),
        ("upper_leg", "lower_leg", ("leg_knee_joint",)),
        ("lower_leg", "foot", ("leg_ankle_pitch_joint", "leg_ankle_roll_joint")))],
    *[("torso", f"{s}_upper_arm", tuple(f"{s}_shoulder_{j}_joint" for j in _PRY)) for s in "lr"],
    *[("pelvis", f"{s}_upper_leg", tuple(f"{s}_leg_hip_{j}_joint" for j in _PRY)) for s in "lr"],
)
_AXIS = {"JointModelRX": "X", "JointModelRY": "Y", "JointModelRZ": "Z"}
_FOLD_TOLERANCE = 1e-9


@dataclass(frozen=True)
class JointGroup:
    """Joints that together turn a child part relative to its parent.

    Attributes:
        parent: parent part name.
        child: child part name.
        joints: joint names (k,), k in 1..3, in chain order.
        sequence: intrinsic Euler sequence (3 letters), the joint axes then the missing ones.
        pre: A_0 (3, 3): parent link -> first joint frame.
        post: A_n (3, 3): last joint frame -> child link.
        offsets: folded fixed rotations theta (k,) [rad] about each joint axis.
        lower: joint lower limits (k,) [rad].
        upper: joint upper limits (k,) [rad].
    """

    parent: str
    child: str
    joints: tuple[str, ...]
    sequence: str
    pre: np.ndarray
    post: np.ndarray
    offsets: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


def _rotation_angle_about(rot: np.ndarray, axis: str) -> float | None:
    """Angle of ``rot`` if it is a rotation about the named axis, else None."""
    vec = Rotation.from_matrix(rot).as_rotvec()
    k = "XYZ".index(axis)
    others = np.delete(vec, k)
    return float(vec[k]) if np.abs(others).max() < _FOLD_TOLERANCE else None


def _group(h: Humanoid, data: pin.Data, parent: str, child: str, joints: tuple[str, ...]
           ) -> JointGroup:
    m = h.pin_model
    ids = [m.getJointId(n) for n in joints]
    axes = "".join(_AXIS.get(m.joints[i].shortname(), "?") for i in ids)
    if "?" in axes:
        raise NotFound(f"joint group {joints} has a non-axis-aligned hinge ({axes})")
    after = [data.oMi[i].rotation for i in ids]
    before = [r @ Rotation.from_rotvec(-CALIBRATION.get(n, 0.0) * np.eye(3)["XYZ".index(a)])
              .as_matrix() for r, n, a in zip(after, joints, axes, strict=True)]
    offsets = np.zeros(len(ids))
    for k in range(1, len(ids)):
        theta = _rotation_angle_about(after[k - 1].T @ before[k], axes[k])
        if theta is None:
            raise NotFound(f"the fixed rotation before {joints[k]} is not about its axis {axes[k]}")
        offsets[k] = theta
    pre = data.oMf[m.getFrameId(_LINK[parent])].rotation.T @ before[0]
    post = data.oMi[ids[-1]].rotation.T @ data.oMf[m.getFrameId(_LINK[child])].rotation
    lower = np.array([h.lower[G1_JOINTS.index(n)] for n in joints])
    upper = np.array([h.upper[G1_JOINTS.index(n)] for n in joints])
    sequence = axes + "".join(a for a in "XYZ" if a not in axes)
    return JointGroup(parent, child, joints, sequence, pre, post, offsets,
                      lower, upper)


def calibration_configuration(h: Humanoid) -> np.ndarray:
    """Pinocchio configuration (nq,) of the calibration pose, base at the origin."""
    q = pin.neutral(h.pin_model)
    for name, value in CALIBRATION.items():
        q[h.pin_q_index[G1_JOINTS.index(name)]] = value
    return q


def joint_groups(h: Humanoid) -> tuple[JointGroup, ...]:
    """The G1's joint groups, derived from its kinematic model."""
    data = h.pin_model.createData()
    pin.framesForwardKinematics(h.pin_model, data, calibration_configuration(h))
    return tuple(_group(h, data, p, c, js) for p, c, js in _GROUPS)


def compose(group: JointGroup, q: np.ndarray) -> np.ndarray:
    """R_rel(q) (3, 3): the child link's rotation in the parent link's frame."""
    angles = np.zeros(3)
    angles[: len(group.joints)] = np.asarray(q) + group.offsets
    return group.pre @ Rotation.from_euler(group.sequence, angles).as_matrix() @ group.post


def decompose(group: JointGroup, rel: np.ndarray) -> np.ndarray:
    """Joint angles (k,) [rad] of the Euler decomposition of ``rel`` (3, 3), clipped to limits."""
    core = group.pre.T @ rel @ group.post.T
    first = Rotation.from_matrix(core).as_euler(group.sequence)
    second = np.array([first[0] + np.pi, np.pi - first[1], first[2] + np.pi])
    second = (second + np.pi) % (2 * np.pi) - np.pi
    k = len(group.joints)
    solutions = [(e + np.pi) % (2 * np.pi) - np.pi for e in (first, second)]
    candidates = [_into_range(e[:k] - group.offsets, group.lower, group.upper)
                  for e in solutions]
    excess = [np.sum(np.maximum(group.lower - c, 0) + np.maximum(c - group.upper, 0))
              + np.sum(np.abs(e[k:])) for c, e in zip(candidates, solutions, strict=True)]
    return np.clip(candidates[int(np.argmin(excess))], group.lower, group.upper)


def _into_range(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Angles (k,) shifted by multiples of 2 pi into [lower, upper] where possible."""
    q = (q + np.pi) % (2 * np.pi) - np.pi
    q = np.where(q < lower, q + 2 * np.pi, q)
    q = np.where(q > upper, q - 2 * np.pi, q)
    return np.where((q < lower) | (q > upper), (q + np.pi) % (2 * np.pi) - np.pi, q)


class Retargeter:
    """Skeleton tracks -> G1 joint trajectories (T, 23), the demonstrated motion q_d."""

    def __init__(self, humanoid: Humanoid) -> None:
        """Derive the joint groups and the links' calibration orientations from the model."""
        self.h = humanoid
        self.groups = joint_groups(humanoid)
        data = humanoid.pin_model.createData()
        pin.framesForwardKinematics(humanoid.pin_model, data, calibration_configuration(humanoid))
        self.calibration = {p: data.oMf[humanoid.pin_model.getFrameId(link)].rotation.copy()
                            for p, link in _LINK.items()}

    def joints(self, tracks: SkeletonTracks) -> np.ndarray:
        """Joint angles (T, 23) [rad] for every frame of ``tracks``."""
        missing = [p for p in _LINK if not p.endswith("foot") and p not in tracks.parts]
        if missing:
            raise InvalidData(f"tracks lack parts {missing}")
        rot = Rotation.from_quat(tracks.orientation.reshape(-1, 4), scalar_first=True)
        mats = rot.as_matrix().reshape(tracks.frames, len(tracks.parts), 3, 3)
        out = np.zeros((tracks.frames, self.h.njoints))
        for t in range(tracks.frames):
            links = self._links(tracks, mats[t])
            for g in self.groups:
                rel = links[g.parent].T @ links[g.child]
                out[t, [G1_JOINTS.index(n) for n in g.joints]] = decompose(g, rel)
        return out

    def _links(self, tracks: SkeletonTracks, mats: np.ndarray) -> dict[str, np.ndarray]:
        parts = {p: mats[tracks.part(p)] for p in _LINK if not p.endswith("foot")}
        for foot in ("l_foot", "r_foot"):
            turned = mats[tracks.part(foot)] if foot in tracks.parts else parts["pelvis"]
            yaw = Rotation.from_matrix(turned).as_euler("ZYX")[0]
            parts[foot] = Rotation.from_rotvec([0.0, 0.0, yaw]).as_matrix()
        return {p: r @ self.calibration[p] for p, r in parts.items()}


def smooth_joints(q: np.ndarray, fps: float, cutoff: float = 3.0) -> np.ndarray:
    """Causal 2nd-order Butterworth low-pass (T, n) of tracked joints, against tracker jitter.

    A real-time pipeline filters like this; the filter starts at rest on the first sample.

    Args:
        q: joint trajectories (T, n) [rad].
        fps: sample rate [Hz].
        cutoff: cut-off frequency [Hz], in (0, fps / 2).
    """
    if not 0 < cutoff < fps / 2:
        raise InvalidParameter(f"cutoff {cutoff} Hz must be in (0, {fps / 2}) Hz")
    b, a = butter(2, cutoff, fs=fps)
    zi = lfilter_zi(b, a)[:, None] * q[0][None, :]
    return lfilter(b, a, q, axis=0, zi=zi)[0]
