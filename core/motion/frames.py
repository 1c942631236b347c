"""Body-part frames from a skeleton stream: what the retargeter reads (Section 3.1.1).

:func:`body_frames` turns a :class:`SkeletonStream` into :class:`SkeletonTracks`: for each part
of :data:`core.balance.tracks.PARTS` (plus the feet, :data:`FOOT_PARTS`) a position [m] and an
orientation in the world frame (x forward, y left, z up), the identity in the calibration pose
(standing straight, arms hanging, palms in, feet forward).

Positions (the default, ``source="positions"``), from limb directions. Each part's z axis runs
along its segment towards the body (distal -> proximal: up in the calibration pose); its y axis
is found as follows, and x = y x z:

- pelvis: y from the right hip to the left; z from the hips' middle to the spine (or chest,
  neck, the shoulders' middle, the first present);
- torso: y from the right shoulder to the left; z from the spine (chest, pelvis, the hips'
  middle) to the neck (the shoulders' middle);
- head: z from the neck to the head, y the torso's (no point of the face is tracked, so the head
  turns with the torso about its own axis); without a head joint, the torso's frame;
- arms: the elbow is a hinge about the arm's y axis, so y = z_upper x (wrist - elbow) / |.|
  when the elbow is bent; legs likewise, with the knee bending the other way,
  y = (ankle - knee) x z_upper / |.|. Upper and lower segment share that y.
  A straight limb (bend below 10 deg) has no hinge axis: y is then the parent's y carried
  along the shortest rotation from the parent's z to the limb's z (the swing, no twist); for
  legs with toe points, the foot's heading instead (y = z x (toe - ankle), the knee turns
  with the foot). Between 10 and 25 deg the two are blended linearly in the bend's sine;
- feet: at the ankle, level, turned to the foot's heading (toe - ankle in the ground plane) or,
  without toes, to the lower leg's x.

These are exact for a body whose elbows and knees are hinges bent 25 deg or more, for any
rotation of the other joints (tests/motion/test_frames.py checks this to 1e-9 on bodies of
:func:`core.balance.skeleton.body_poses`). A straight limb's twist about its own axis cannot be
seen in positions: there the result is the untwisted swing.

Orientations (``source="orientations"``): a stream whose importer gives each segment's rotation
from the calibration pose (DeepMimic) may give the parts' orientations directly; they then also
carry the twist of straight limbs. ``source="auto"`` uses them when the stream has them. For a
bent limb both sources agree (DeepMimic's hinges are the elbows and knees: tested on real clips).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

from core.balance.tracks import PARTS, SkeletonTracks, validate_tracks
from core.errors import InvalidData, InvalidParameter
from core.motion.resample import is_uniform, resample
from core.motion.skeleton import SkeletonStream

__all__ = ["FOOT_PARTS", "ORIENTATION_JOINTS", "SOURCES", "BEND_NONE", "BEND_FULL",
           "body_frames", "part_matrices"]

FOOT_PARTS: tuple[str, ...] = ("l_foot", "r_foot")
SOURCES: tuple[str, ...] = ("auto", "positions", "orientations")
BEND_NONE = float(np.sin(np.radians(10.0)))
"""Below this sine of the elbow or knee bend the hinge axis is not used."""
BEND_FULL = float(np.sin(np.radians(25.0)))
"""From this sine of the bend up, the hinge axis alone gives the limb's y axis."""
ORIENTATION_JOINTS: dict[str, str] = {
    "pelvis": "pelvis", "torso": "spine", "head": "neck", "l_upper_arm": "l_shoulder",
    "l_lower_arm": "l_elbow", "r_upper_arm": "r_shoulder", "r_lower_arm": "r_elbow",
    "l_upper_leg": "l_hip", "l_lower_leg": "l_knee", "r_upper_leg": "r_hip",
    "r_lower_leg": "r_knee",
}
"""The joint whose orientation (the segment it drives) is each part's, for ``orientations``."""
_TINY = 1e-9
Vec = NDArray[np.float64]


def body_frames(stream: SkeletonStream, *, rate: float | None = None, source: str = "auto",
                name: str = "") -> SkeletonTracks:
    """Body-part tracks of ``stream`` (module docstring), at the stream's own rate.

    Args:
        stream: joint positions (and maybe orientations), z up.
        rate: the tracks' rate [Hz]; None keeps the stream's (its times must then be evenly
            spaced); else the stream is first resampled (:func:`core.motion.resample`).
        source: ``"positions"``, ``"orientations"`` or ``"auto"`` (orientations if present).
        name: what the motion is.

    Returns:
        Tracks of :data:`PARTS` + :data:`FOOT_PARTS` at ``rate`` (or the stream's rate).

    Raises:
        InvalidParameter: an unknown source, or orientations asked of a stream without them.
        InvalidData: uneven times without a ``rate``, or two joints at one point (naming the
            part and sample).
    """
    if source not in SOURCES:
        raise InvalidParameter(f"source {source!r} must be one of {SOURCES}")
    if rate is not None:
        stream = resample(stream, rate)
    elif not is_uniform(stream):
        raise InvalidData("the stream's sample times are uneven; give a rate to resample it "
                          f"to (its median rate is {stream.rate:.2f} Hz)")
    use_q = source == "orientations" or (source == "auto" and stream.orientations is not None)
    if use_q and stream.orientations is None:
        raise InvalidParameter("source 'orientations' needs a stream with orientations")
    mats = part_matrices(stream)
    if use_q:
        mats.update(_orientation_matrices(stream))
    parts = PARTS + FOOT_PARTS
    quat = np.stack([Rotation.from_matrix(mats[p]).as_quat(scalar_first=True) for p in parts],
                    axis=1)
    pos = np.stack([_part_position(stream, p) for p in parts], axis=1)
    return validate_tracks(stream.rate, parts, pos, quat, name)


def part_matrices(stream: SkeletonStream) -> dict[str, Vec]:
    """Rotation matrices (T, 3, 3) of every part from joint positions (columns x, y, z).

    Raises:
        InvalidData: a segment of zero length (naming the part and sample).
    """
    get = stream.joint
    hips_mid = 0.5 * (get("l_hip") + get("r_hip"))
    shoulders_mid = 0.5 * (get("l_shoulder") + get("r_shoulder"))
    up = _first(stream, ("spine", "chest", "neck"), shoulders_mid)
    m = {"pelvis": _frame("pelvis", up - hips_mid, get("l_hip") - get("r_hip"))}
    base = _first(stream, ("spine", "chest", "pelvis"), hips_mid)
    neck = _first(stream, ("neck",), shoulders_mid)
    m["torso"] = _frame("torso", neck - base, get("l_shoulder") - get("r_shoulder"))
    m["head"] = (_frame("head", get("head") - neck, m["torso"][..., 1]) if stream.has("head")
                 else m["torso"])
    for s in "lr":
        m.update(_arm(s, get, m["torso"]))
        m.update(_leg(s, stream, get, m["pelvis"]))
    return m


def _first(stream: SkeletonStream, names: tuple[str, ...], default: Vec) -> Vec:
    return next((stream.joint(n) for n in names if stream.has(n)), default)


def _unit(part: str, v: Vec) -> Vec:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(n < _TINY):
        k = int(np.flatnonzero(n[..., 0] < _TINY)[0])
        raise InvalidData(f"the {part}'s direction is undefined at sample {k}: two of its "
                          "joints are at one point")
    return v / n


def _frame(part: str, z_dir: Vec, y_hint: Vec) -> Vec:
    """Matrices (T, 3, 3) with z along ``z_dir`` and y the part of ``y_hint`` normal to it."""
    z = _unit(part, z_dir)
    y = _unit(part, y_hint - np.sum(y_hint * z, axis=-1, keepdims=True) * z)
    return np.stack([np.cross(y, z), y, z], axis=-1)


def _swing(parent: Vec, z: Vec) -> Vec:
    """The parent's y axis carried by the shortest rotation from its z axis to ``z`` (T, 3)."""
    pz, py = parent[..., 2], parent[..., 1]
    k = np.cross(pz, z)
    c = np.sum(pz * z, axis=-1, keepdims=True)
    turned = py * c + np.cross(k, py) + k * np.sum(k * py, axis=-1, keepdims=True) / np.maximum(
        1.0 + c, _TINY)
    return np.where(1.0 + c > 1e-3, turned, py)  # z opposite the parent's: no shortest turn


def _hinge_blend(hinge: Vec, fallback: Vec, z: Vec) -> Vec:
    """The y axis from the hinge where the limb bends enough, else ``fallback``, normal to ``z``."""
    s = np.linalg.norm(hinge, axis=-1, keepdims=True)
    w = np.clip((s - BEND_NONE) / (BEND_FULL - BEND_NONE), 0.0, 1.0)
    fb = fallback - np.sum(fallback * z, axis=-1, keepdims=True) * z
    fb = fb / np.maximum(np.linalg.norm(fb, axis=-1, keepdims=True), _TINY)
    return w * hinge / np.maximum(s, _TINY) + (1.0 - w) * fb


def _arm(s: str, get: Callable[[str], Vec], torso: Vec) -> dict[str, Vec]:
    shoulder, elbow, wrist = get(f"{s}_shoulder"), get(f"{s}_elbow"), get(f"{s}_wrist")
    z_up = _unit(f"{s}_upper_arm", shoulder - elbow)
    z_lo = _unit(f"{s}_lower_arm", elbow - wrist)
    hinge = np.cross(z_up, -z_lo)
    y = _hinge_blend(hinge, _swing(torso, z_up), z_up)
    return {f"{s}_upper_arm": _frame(f"{s}_upper_arm", z_up, y),
            f"{s}_lower_arm": _frame(f"{s}_lower_arm", z_lo, y)}


def _leg(s: str, stream: SkeletonStream, get: Callable[[str], Vec], pelvis: Vec
         ) -> dict[str, Vec]:
    hip, knee, ankle = get(f"{s}_hip"), get(f"{s}_knee"), get(f"{s}_ankle")
    z_up = _unit(f"{s}_upper_leg", hip - knee)
    z_lo = _unit(f"{s}_lower_leg", knee - ankle)
    hinge = np.cross(-z_lo, z_up)
    if stream.has(f"{s}_toe"):
        fallback = np.cross(z_lo, get(f"{s}_toe") - ankle)
    else:
        fallback = _swing(pelvis, z_up)
    y = _hinge_blend(hinge, fallback, z_up)
    lower = _frame(f"{s}_lower_leg", z_lo, y)
    return {f"{s}_upper_leg": _frame(f"{s}_upper_leg", z_up, y), f"{s}_lower_leg": lower,
            f"{s}_foot": _foot(s, stream, get, lower)}


def _foot(s: str, stream: SkeletonStream, get: Callable[[str], Vec], lower: Vec) -> Vec:
    """Level foot frames turned to the foot's heading (module docstring)."""
    ahead = get(f"{s}_toe") - get(f"{s}_ankle") if stream.has(f"{s}_toe") else lower[..., 0]
    ahead = ahead * np.array([1.0, 1.0, 0.0])
    up = np.broadcast_to(np.array([0.0, 0.0, 1.0]), ahead.shape)
    x = _unit(f"{s}_foot", ahead)
    return np.stack([x, np.cross(up, x), up], axis=-1)


def _orientation_matrices(stream: SkeletonStream) -> dict[str, Vec]:
    """Matrices of the parts whose joint carries an orientation (``ORIENTATION_JOINTS``)."""
    assert stream.orientations is not None
    out = {}
    for part, joint in ORIENTATION_JOINTS.items():
        if stream.has(joint):
            q = stream.orientations[:, stream.joints.index(joint)]
            out[part] = Rotation.from_quat(q, scalar_first=True).as_matrix()
    return out


def _part_position(stream: SkeletonStream, part: str) -> Vec:
    """A part's position: its proximal joint (the hips' middle for a pelvis not tracked)."""
    joint = {"pelvis": "pelvis", "torso": "spine", "head": "neck", "l_foot": "l_ankle",
             "r_foot": "r_ankle"}.get(part)
    if joint is None:
        segment = part.split("_", 1)[1]
        joint = f"{part[0]}_" + {"upper_arm": "shoulder", "lower_arm": "elbow",
                                 "upper_leg": "hip", "lower_leg": "knee"}[segment]
    if stream.has(joint):
        return stream.joint(joint)
    hips_mid = 0.5 * (stream.joint("l_hip") + stream.joint("r_hip"))
    shoulders_mid = 0.5 * (stream.joint("l_shoulder") + stream.joint("r_shoulder"))
    fallbacks = {"pelvis": hips_mid, "torso": _first(stream, ("chest", "pelvis"), hips_mid),
                 "head": shoulders_mid}
    return fallbacks[part]
