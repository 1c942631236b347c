"""Joint maps: the joints of common skeletons onto the canonical names of :data:`JOINTS`.

A :class:`JointMap` names a skeleton's joints in their usual order (the order of an NPY file's
joint axis) and says which canonical joint each gives. A canonical joint the skeleton lacks may
be derived as the mean of some of its joints (``pelvis`` = the hips' middle for COCO); joints
with no canonical counterpart (eyes, fingers, collar bones) are left out.

Maps (:data:`JOINT_MAPS`):

- ``canonical``: the canonical names themselves (:data:`JOINTS`).
- ``kinect_v2``: Microsoft Kinect v2's 25 joints in its ``JointType`` order (SpineBase = 0 ..
  ThumbRight = 24). SpineShoulder (the base of the neck) is ``neck``; Kinect's Neck, the hand
  tips and thumbs are left out; FootLeft/FootRight (the front of the foot) are the toes. Camera
  space, metres, y up.
- ``coco17``: COCO keypoints (nose, eyes, ears, shoulders, elbows, wrists, hips, knees,
  ankles). Derived: ``pelvis`` the hips' middle, ``neck`` the shoulders' middle, ``head`` the
  ears' middle.
- ``h36m17``: Human3.6M's 17 joints in the order of 3-D pose estimation (VideoPose3D): Hip,
  RHip, RKnee, RFoot, LHip, LKnee, LFoot, Spine, Thorax, Nose, Head, LShoulder, LElbow,
  LWrist, RShoulder, RElbow, RWrist. RFoot/LFoot are the ankles; Thorax is ``neck``. Data are
  usually millimetres.
- ``smpl24``: SMPL's 24 joints (pelvis, left_hip, right_hip, spine1, ..., left_hand,
  right_hand). spine1 is ``spine``, spine3 ``chest``; left_foot/right_foot are the toes; the
  collars and spine2 are left out. Metres, y up.
- ``deepmimic``: the bodies of DeepMimic's humanoid (root, chest, neck, right_hip, ...,
  left_wrist): joint origins only, see :mod:`core.motion.deepmimic` for the full importer.
- ``bvh``: the joint names of CMU motion capture in BVH and of Mixamo (Hips, Spine, Spine1,
  Neck, Head, LeftArm = shoulder, LeftForeArm = elbow, LeftHand = wrist, LeftUpLeg = hip,
  LeftLeg = knee, LeftFoot = ankle, LeftToeBase = toe, and Right...). A namespace prefix
  (``mixamorig:Hips``) is dropped before the names are looked up.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidParameter, RecordingFormatError
from core.motion.skeleton import JOINTS

__all__ = ["JointMap", "JOINT_MAPS", "joint_map", "apply_map", "strip_namespace"]


@dataclass(frozen=True)
class JointMap:
    """How a skeleton's joints give the canonical ones.

    Attributes:
        name: the map's name.
        joints: the skeleton's joint names, in the skeleton's own order.
        canonical: canonical name -> the skeleton's joints whose mean it is (one for a
            direct counterpart).
        doc: what the skeleton is.
    """

    name: str
    joints: tuple[str, ...]
    canonical: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    doc: str = ""


def _direct(pairs: str) -> dict[str, tuple[str, ...]]:
    """``"a=b c=d"`` -> ``{b: (a,), d: (c,)}`` (source = canonical)."""
    out: dict[str, tuple[str, ...]] = {}
    for pair in pairs.split():
        source, canon = pair.split("=")
        out[canon] = (source,)
    return out


def _sided(template: str, left: str, right: str) -> str:
    return " ".join(template.format(S=side, s=s) for side, s in ((left, "l"), (right, "r")))


_KINECT = ("SpineBase SpineMid Neck Head ShoulderLeft ElbowLeft WristLeft HandLeft ShoulderRight "
           "ElbowRight WristRight HandRight HipLeft KneeLeft AnkleLeft FootLeft HipRight "
           "KneeRight AnkleRight FootRight SpineShoulder HandTipLeft ThumbLeft HandTipRight "
           "ThumbRight").split()
_COCO = ("nose left_eye right_eye left_ear right_ear left_shoulder right_shoulder left_elbow "
         "right_elbow left_wrist right_wrist left_hip right_hip left_knee right_knee left_ankle "
         "right_ankle").split()
_H36M = ("Hip RHip RKnee RFoot LHip LKnee LFoot Spine Thorax Nose Head LShoulder LElbow LWrist "
         "RShoulder RElbow RWrist").split()
_SMPL = ("pelvis left_hip right_hip spine1 left_knee right_knee spine2 left_ankle right_ankle "
         "spine3 left_foot right_foot neck left_collar right_collar head left_shoulder "
         "right_shoulder left_elbow right_elbow left_wrist right_wrist left_hand "
         "right_hand").split()
_DEEPMIMIC = ("root chest neck right_hip right_knee right_ankle right_shoulder right_elbow "
              "right_wrist left_hip left_knee left_ankle left_shoulder left_elbow "
              "left_wrist").split()
_BVH = ("Hips Spine Spine1 Neck Head LeftArm LeftForeArm LeftHand LeftUpLeg LeftLeg LeftFoot "
        "LeftToeBase RightArm RightForeArm RightHand RightUpLeg RightLeg RightFoot "
        "RightToeBase").split()

JOINT_MAPS: dict[str, JointMap] = {m.name: m for m in (
    JointMap("canonical", JOINTS, {j: (j,) for j in JOINTS}, "the canonical names"),
    JointMap("kinect_v2", tuple(_KINECT), _direct(
        "SpineBase=pelvis SpineMid=spine SpineShoulder=neck Head=head " + _sided(
            "Shoulder{S}={s}_shoulder Elbow{S}={s}_elbow Wrist{S}={s}_wrist Hand{S}={s}_hand "
            "Hip{S}={s}_hip Knee{S}={s}_knee Ankle{S}={s}_ankle Foot{S}={s}_toe",
            "Left", "Right")), "Kinect v2, 25 joints"),
    JointMap("coco17", tuple(_COCO), {
        **_direct(_sided("{S}_shoulder={s}_shoulder {S}_elbow={s}_elbow {S}_wrist={s}_wrist "
                         "{S}_hip={s}_hip {S}_knee={s}_knee {S}_ankle={s}_ankle",
                         "left", "right")),
        "pelvis": ("left_hip", "right_hip"), "neck": ("left_shoulder", "right_shoulder"),
        "head": ("left_ear", "right_ear")}, "COCO keypoints, 17"),
    JointMap("h36m17", tuple(_H36M), _direct(
        "Hip=pelvis Spine=spine Thorax=neck Head=head " + _sided(
            "{S}Shoulder={s}_shoulder {S}Elbow={s}_elbow {S}Wrist={s}_wrist {S}Hip={s}_hip "
            "{S}Knee={s}_knee {S}Foot={s}_ankle", "L", "R")), "Human3.6M, 17 joints"),
    JointMap("smpl24", tuple(_SMPL), _direct(
        "pelvis=pelvis spine1=spine spine3=chest neck=neck head=head " + _sided(
            "{S}_shoulder={s}_shoulder {S}_elbow={s}_elbow {S}_wrist={s}_wrist "
            "{S}_hand={s}_hand {S}_hip={s}_hip {S}_knee={s}_knee {S}_ankle={s}_ankle "
            "{S}_foot={s}_toe", "left", "right")), "SMPL, 24 joints"),
    JointMap("deepmimic", tuple(_DEEPMIMIC), _direct(
        "root=pelvis chest=spine neck=neck " + _sided(
            "{S}_shoulder={s}_shoulder {S}_elbow={s}_elbow {S}_wrist={s}_wrist {S}_hip={s}_hip "
            "{S}_knee={s}_knee {S}_ankle={s}_ankle", "left", "right")),
        "DeepMimic humanoid, 15 bodies"),
    JointMap("bvh", tuple(_BVH), _direct(
        "Hips=pelvis Spine=spine Spine1=chest Neck=neck Head=head " + _sided(
            "{S}Arm={s}_shoulder {S}ForeArm={s}_elbow {S}Hand={s}_wrist {S}UpLeg={s}_hip "
            "{S}Leg={s}_knee {S}Foot={s}_ankle {S}ToeBase={s}_toe", "Left", "Right")),
        "CMU / Mixamo BVH names"),
)}
"""The documented maps (module docstring), by name."""


def joint_map(name: str) -> JointMap:
    """The map called ``name``.

    Raises:
        InvalidParameter: no such map (the message lists them).
    """
    if name not in JOINT_MAPS:
        raise InvalidParameter(f"joint map {name!r} is unknown; known: {sorted(JOINT_MAPS)}")
    return JOINT_MAPS[name]


def strip_namespace(name: str) -> str:
    """A joint name without its namespace prefix (``mixamorig:Hips`` -> ``Hips``)."""
    return name.rsplit(":", 1)[-1]


def apply_map(jmap: JointMap, names: Sequence[str], positions: NDArray[np.float64], *,
              where: str = "skeleton", strict: bool = True
              ) -> tuple[tuple[str, ...], NDArray[np.float64]]:
    """The canonical joints of positions named in a skeleton's own names.

    Args:
        jmap: the map.
        names: (J,) the skeleton's names of the joints along positions' axis 1.
        positions: (T, J, 3).
        where: how the data are called in messages.
        strict: refuse names the map does not know (for files that list joints on purpose,
            a CSV header); False leaves them out (a BVH's fingers).

    Returns:
        Canonical names (J',) and their positions (T, J', 3), in the order of :data:`JOINTS`.

    Raises:
        RecordingFormatError: a name the map does not know (with ``strict``), or a name
            given twice.
    """
    names = [strip_namespace(n) for n in names]
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise RecordingFormatError(f"{where}: joints {twice} are given twice")
    unknown = [n for n in names if n not in jmap.joints]
    if strict and unknown:
        raise RecordingFormatError(f"{where}: joints {unknown} are not in the joint map "
                                   f"{jmap.name!r}; it has {list(jmap.joints)}")
    index = {n: i for i, n in enumerate(names)}
    out_names, out = [], []
    for canon in JOINTS:
        sources = jmap.canonical.get(canon, ())
        if sources and all(s in index for s in sources):
            out_names.append(canon)
            out.append(np.mean([positions[:, index[s]] for s in sources], axis=0))
    if not out:
        raise RecordingFormatError(f"{where}: no joint of the map {jmap.name!r} is present "
                                   f"(got {list(names)[:8]}...)")
    return tuple(out_names), np.stack(out, axis=1)
