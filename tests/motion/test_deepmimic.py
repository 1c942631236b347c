from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pybullet_data
import pytest

from core.errors import RecordingFormatError
from core.motion.deepmimic import (
    DEEPMIMIC_JOINTS,
    DEEPMIMIC_SCALE,
    URDF_OFFSETS,
    parse_deepmimic,
    read_deepmimic,
)

MOTIONS = Path(pybullet_data.getDataPath()) / "data" / "motions"
IDENTITY = [1.0, 0.0, 0.0, 0.0]


def _quat_about(axis: str, angle: float) -> list[float]:
    """w, x, y, z of a rotation about a coordinate axis."""
    v = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1)}[axis]
    return [np.cos(angle / 2), *(np.sin(angle / 2) * np.array(v))]


def _frame(duration, root, root_q=IDENTITY, r_knee=0.0, l_elbow=0.0, l_shoulder=IDENTITY):
    """One DeepMimic frame: duration, root, root rotation, chest, neck, right leg, right arm,
    left leg, left arm (the layout of humanoid_pose_interpolator.py)."""
    return ([duration, *root, *root_q, *IDENTITY, *IDENTITY,
             *IDENTITY, r_knee, *IDENTITY, *IDENTITY, 0.0,
             *IDENTITY, 0.0, *IDENTITY, *l_shoulder, l_elbow])


def _rot_y(a):  # y-up frame: yaw
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _expected(root, yaw, r_knee, l_elbow, l_shoulder_x):
    """Joint positions of the hand-written frames, computed here in the file's y-up frame with
    the humanoid's offsets in metres, then written z up as (x, -z, y)."""
    o = {k: 0.25 * np.array(v) for k, v in {
        "chest": (0, 0.944604, 0), "neck": (0, 0.895576, 0), "head": (0, 0.7, 0),
        "r_hip": (0, 0, 0.339548), "l_hip": (0, 0, -0.339548), "knee": (0, -1.686184, 0),
        "ankle": (0, -1.639480, 0), "toe": (0.534, -0.2, 0),
        "r_sh": (-0.0962, 0.974, 0.73244), "l_sh": (-0.0962, 0.974, -0.73244),
        "elbow": (0, -1.099152, 0), "wrist": (0, -1.035788, 0)}.items()}
    R = _rot_y(yaw)
    p = {"pelvis": np.array(root, float)}
    p["spine"] = p["pelvis"] + R @ o["chest"]
    p["neck"] = p["spine"] + R @ o["neck"]
    p["head"] = p["neck"] + R @ o["head"]
    for s in "lr":
        p[f"{s}_hip"] = p["pelvis"] + R @ o[f"{s}_hip"]
        knee = R @ _rot_z(r_knee) if s == "r" else R
        p[f"{s}_knee"] = p[f"{s}_hip"] + R @ o["knee"]
        p[f"{s}_ankle"] = p[f"{s}_knee"] + knee @ o["ankle"]
        p[f"{s}_toe"] = p[f"{s}_ankle"] + knee @ o["toe"]
        upper = R @ _rot_x(l_shoulder_x) if s == "l" else R
        fore = upper @ _rot_z(l_elbow) if s == "l" else upper
        p[f"{s}_shoulder"] = p["spine"] + R @ o[f"{s}_sh"]
        p[f"{s}_elbow"] = p[f"{s}_shoulder"] + upper @ o["elbow"]
        p[f"{s}_wrist"] = p[f"{s}_elbow"] + fore @ o["wrist"]
    yup = np.array([p[j] for j in DEEPMIMIC_JOINTS])
    return np.stack([yup[:, 0], -yup[:, 2], yup[:, 1]], axis=1)


CASES = [((0.0, 0.9, 0.0), 0.0, 0.0, 0.0, 0.0),
         ((0.3, 0.8, -0.2), np.pi / 2, -1.2, 0.9, 0.4),
         ((0.5, 0.85, 0.1), -0.7, -0.3, 1.5, -1.1)]


def _text(cases, durations=(0.025, 0.025, 0.0)):
    frames = [_frame(d, root, _quat_about("y", yaw), knee, elbow, _quat_about("x", sx))
              for d, (root, yaw, knee, elbow, sx) in zip(durations, cases, strict=True)]
    return json.dumps({"Loop": "none", "Frames": frames})


def test_forward_kinematics_equals_positions_computed_by_hand() -> None:
    s = parse_deepmimic(_text(CASES))
    assert s.joints == DEEPMIMIC_JOINTS
    np.testing.assert_allclose(s.t, [0.0, 0.025, 0.05])
    for k, case in enumerate(CASES):
        np.testing.assert_allclose(s.positions[k], _expected(*case), atol=1e-12)


def test_rest_pose_orientations_are_the_identity_and_rotations_are_turned_z_up() -> None:
    s = parse_deepmimic(_text(CASES))
    np.testing.assert_allclose(np.abs(s.orientations[0, :, 0]), 1.0)
    # a yaw of pi/2 about the file's y (up) is a yaw of pi/2 about the world's z
    pelvis = s.orientations[1, 0]
    np.testing.assert_allclose(pelvis, [np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)], atol=1e-12)


def test_offsets_are_those_of_pybullets_humanoid_urdf() -> None:
    text = (Path(pybullet_data.getDataPath()) / "humanoid" / "humanoid.urdf").read_bytes()
    root = ET.fromstring(text.rstrip(b"\x00").decode())
    joints = {j.get("name"): tuple(float(v) for v in j.find("origin").get("xyz").split())
              for j in root.findall("joint")}
    for name in ("chest", "neck", "right_hip", "left_hip", "right_shoulder", "left_shoulder"):
        assert URDF_OFFSETS[name] == pytest.approx(joints[name])
    for name in ("knee", "ankle", "elbow", "wrist"):
        assert URDF_OFFSETS[name] == pytest.approx(joints[f"left_{name}"])
        assert URDF_OFFSETS[name] == pytest.approx(joints[f"right_{name}"])
    assert DEEPMIMIC_SCALE == 0.25


def test_real_clips_have_a_persons_size_on_the_floor_at_their_own_rate() -> None:
    walk = read_deepmimic(MOTIONS / "humanoid3d_walk.txt")
    assert walk.rate == pytest.approx(1 / 0.033332, rel=1e-6)
    p = walk.positions
    soles = np.minimum(walk.joint("l_toe")[:, 2], walk.joint("r_toe")[:, 2])
    assert np.all(np.abs(soles) < 0.03)  # one foot is on the floor at every sample
    height = p[:, DEEPMIMIC_JOINTS.index("head"), 2].max() + 0.1025  # the head sphere's radius
    assert 1.5 < height < 1.8
    thigh = np.linalg.norm(walk.joint("l_hip") - walk.joint("l_knee"), axis=1)
    np.testing.assert_allclose(thigh, 0.421546, atol=1e-9)
    roll = read_deepmimic(MOTIONS / "humanoid3d_roll.txt")
    assert len(np.unique(np.round(np.diff(roll.t), 6))) == 2  # the file's own, uneven times


@pytest.mark.parametrize(("text", "words"), [
    ("[1, 2]", "object with a list 'Frames'"),
    ("{not json", "not JSON"),
    (json.dumps({"Frames": [[0.1] * 44]}), "1 frames"),
    (json.dumps({"Frames": [[0.1] * 44, [0.1] * 43]}), "frame 1 must be 44 numbers"),
    (_text(CASES, (0.03, 0.0, 0.0)), "frame 1 has duration 0.0"),
    (_text(CASES).replace("0.025", "NaN", 1), "frame 0 has NaN"),
])
def test_bad_files_are_refused_naming_the_problem(text, words) -> None:
    with pytest.raises(RecordingFormatError, match=words):
        parse_deepmimic(text)


def test_a_zero_quaternion_and_an_oversized_file_are_refused(tmp_path) -> None:
    doc = json.loads(_text(CASES))
    doc["Frames"][2][8:12] = [0.0, 0.0, 0.0, 0.0]
    with pytest.raises(RecordingFormatError, match="chest rotation of frame 2 has norm 0.000"):
        parse_deepmimic(json.dumps(doc))
    f = tmp_path / "big.txt"
    f.write_text(_text(CASES))
    with pytest.raises(RecordingFormatError, match="exceeds the limit of 100"):
        read_deepmimic(f, max_bytes=100)
