from __future__ import annotations

import numpy as np
import pytest

from core.errors import RecordingFormatError
from core.motion import REQUIRED_JOINTS
from core.motion.joint_maps import JOINT_MAPS
from core.motion.positions import parse_positions_csv, read_positions_csv, read_positions_npy

# Spot checks written from each skeleton's documentation: canonical joint -> the source
# joints whose mean it must be.
EXPECTED = {
    "kinect_v2": {"pelvis": ["SpineBase"], "spine": ["SpineMid"], "neck": ["SpineShoulder"],
                  "head": ["Head"], "l_wrist": ["WristLeft"], "l_hand": ["HandLeft"],
                  "r_toe": ["FootRight"], "r_ankle": ["AnkleRight"], "l_hip": ["HipLeft"]},
    "coco17": {"pelvis": ["left_hip", "right_hip"], "neck": ["left_shoulder", "right_shoulder"],
               "head": ["left_ear", "right_ear"], "r_ankle": ["right_ankle"],
               "l_elbow": ["left_elbow"]},
    "h36m17": {"pelvis": ["Hip"], "neck": ["Thorax"], "head": ["Head"], "l_ankle": ["LFoot"],
               "r_ankle": ["RFoot"], "r_wrist": ["RWrist"], "spine": ["Spine"]},
    "smpl24": {"pelvis": ["pelvis"], "spine": ["spine1"], "chest": ["spine3"],
               "l_toe": ["left_foot"], "r_hand": ["right_hand"], "l_shoulder": ["left_shoulder"]},
    "deepmimic": {"pelvis": ["root"], "spine": ["chest"], "r_knee": ["right_knee"],
                  "l_wrist": ["left_wrist"]},
    "bvh": {"pelvis": ["Hips"], "l_shoulder": ["LeftArm"], "l_elbow": ["LeftForeArm"],
            "l_wrist": ["LeftHand"], "l_hip": ["LeftUpLeg"], "l_knee": ["LeftLeg"],
            "l_ankle": ["LeftFoot"], "r_toe": ["RightToeBase"], "chest": ["Spine1"]},
}
ABSENT = {"kinect_v2": ["chest"], "coco17": ["spine", "l_toe"], "h36m17": ["l_toe"]}
UNITS = {"kinect_v2": ("m", 1.0), "coco17": ("cm", 0.01), "h36m17": ("mm", 0.001),
         "smpl24": ("m", 1.0), "deepmimic": ("m", 1.0), "bvh": ("inch", 0.0254)}


def _source(name, T=4, seed=0):
    joints = JOINT_MAPS[name].joints
    return joints, np.random.default_rng(seed).normal(size=(T, len(joints), 3))


def _csv(joints, pos, rate=50.0):
    head = ",".join(["t"] + [f"{j}_{a}" for j in joints for a in "xyz"])
    rows = [",".join([repr(k / rate)] + [repr(float(v)) for v in pos[k].ravel()])
            for k in range(len(pos))]
    return "\n".join([head, *rows])


def _check(name, stream, joints, pos, scale, up_axis):
    want_yup = up_axis == "y"
    for canon, sources in EXPECTED[name].items():
        raw = np.mean([pos[:, joints.index(s)] for s in sources], axis=0) * scale
        if want_yup:
            raw = np.stack([raw[:, 0], -raw[:, 2], raw[:, 1]], axis=1)
        np.testing.assert_allclose(stream.joint(canon), raw, atol=1e-12, err_msg=canon)
    assert set(REQUIRED_JOINTS) <= set(stream.joints)
    assert not set(ABSENT.get(name, ())) & set(stream.joints)


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_map_reads_a_csv_to_its_documented_joints(name) -> None:
    joints, pos = _source(name)
    unit, scale = UNITS[name]
    s = parse_positions_csv(_csv(joints, pos), joints=name, unit=unit, up_axis="y")
    assert s.rate == pytest.approx(50.0)
    _check(name, s, joints, pos, scale, "y")


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_map_reads_an_npy_in_its_joint_order(name, tmp_path) -> None:
    joints, pos = _source(name, seed=1)
    unit, scale = UNITS[name]
    f = tmp_path / "p.npy"
    np.save(f, pos.reshape(len(pos), -1) if name == "smpl24" else pos)  # (T, 3J) too
    s = read_positions_npy(f, joints=name, rate=120.0, unit=unit, up_axis="z")
    assert s.rate == pytest.approx(120.0)
    _check(name, s, joints, pos, scale, "z")


def test_a_csv_file_in_any_column_order(tmp_path) -> None:
    joints, pos = _source("coco17")
    order = np.random.default_rng(4).permutation(len(joints))
    f = tmp_path / "a.csv"
    f.write_text(_csv([joints[i] for i in order], pos[:, order]))
    s = read_positions_csv(f, joints="coco17")
    _check("coco17", s, joints, pos, 1.0, "z")


@pytest.mark.parametrize(("change", "words"), [
    (lambda t: t.replace("left_eye_x,left_eye_y,left_eye_z", "eye_x,eye_y,eye_z"),
     r"joints \['eye'\] are not in the joint map 'coco17'"),
    (lambda t: t.replace("left_eye_y", "left_eye_q"), "columns 5-7"),
    (lambda t: t.replace("t,", "time,", 1), "header must be t"),
    (lambda t: "\n".join(t.splitlines()[:2]), "at least 2 rows"),
    (lambda t: t + "\n1.0,2", "row 6 has 2 cells"),
])
def test_bad_csv_files_are_refused_naming_the_problem(change, words) -> None:
    joints, pos = _source("coco17")
    with pytest.raises(RecordingFormatError, match=words):
        parse_positions_csv(change(_csv(joints, pos)), joints="coco17")


def test_nan_and_missing_joints_are_named() -> None:
    joints, pos = _source("coco17")
    pos[2, joints.index("right_knee"), 1] = np.nan
    with pytest.raises(RecordingFormatError, match="sample 2, joint 'right_knee'"):
        parse_positions_csv(_csv(joints, pos), joints="coco17")
    keep = [i for i, j in enumerate(joints) if j != "left_wrist"]
    joints, pos = _source("coco17")
    with pytest.raises(RecordingFormatError, match="joint 'l_wrist' is missing"):
        parse_positions_csv(_csv([joints[i] for i in keep], pos[:, keep]), joints="coco17")


def test_bad_npy_files_are_refused_before_their_data_are_read(tmp_path) -> None:
    f = tmp_path / "p.npy"
    np.save(f, np.zeros((5, 16, 3)))
    with pytest.raises(RecordingFormatError, match=r"expected numbers \(T, 17, 3\)"):
        read_positions_npy(f, joints="coco17", rate=30.0)
    np.save(f, np.array([{"a": 1}] * 5, dtype=object), allow_pickle=True)
    with pytest.raises(RecordingFormatError, match="object"):
        read_positions_npy(f, joints="coco17", rate=30.0)
    f.write_bytes(b"not an npy")
    with pytest.raises(RecordingFormatError, match="not a readable NPY"):
        read_positions_npy(f, joints="coco17", rate=30.0)
    np.save(f, np.zeros((5, 17, 3)))
    with pytest.raises(RecordingFormatError, match="rate 2000.0 Hz"):
        read_positions_npy(f, joints="coco17", rate=2000.0)
