"""server.uploads: motion files (BVH, DeepMimic, joint positions) become skeleton recordings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet_data
import pytest

from core.errors import InvalidData, RecordingFormatError
from core.io import RecordingLimits, Segment, load_recording, segment_skeleton
from core.motion import parse_bvh, read_deepmimic
from core.motion.joint_maps import JOINT_MAPS
from server.uploads import MotionOptions, StagedFile, Staging, assemble_recording
from tests.motion.samples import body_bvh

WALK = Path(pybullet_data.getDataPath()) / "data/motions/humanoid3d_walk.txt"


def _upload(tmp: Path, files, task="other", fps=None, motion=MotionOptions(), path_joint="pelvis"):
    with Staging(tmp / "staging", 10**8) as staging:
        staged = []
        for name, data in files:
            path = staging.new_path(name)
            path.write_bytes(data)
            staged.append(StagedFile(name, path))
        return assemble_recording(staged, task=task, fps=fps, target_root=tmp / "uploads",
                                  limits=RecordingLimits(), motion=motion, path_joint=path_joint)


def test_a_bvh_becomes_a_skeleton_recording_at_its_own_rate(tmp_path) -> None:
    text = body_bvh()
    rec, folder = _upload(tmp_path, [("walk.bvh", text.encode())],
                          motion=MotionOptions(unit="cm"))
    want = parse_bvh(text, unit="cm")
    assert rec.files == ("trajectory.npz", "skeleton.npz")
    assert rec.fps == 120.0 and rec.frame_count == 60
    loaded = load_recording(folder)
    np.testing.assert_allclose(loaded.skeleton.positions, want.positions, atol=1e-15)
    np.testing.assert_allclose(loaded.position, want.joint("pelvis"))  # the pelvis path
    assert loaded.extra["motion_format"] == "bvh" and loaded.extra["unit"] == "cm"


def test_a_deepmimic_clip_as_txt_or_json_keeps_its_own_times(tmp_path) -> None:
    want = read_deepmimic(WALK)
    for name in ("walk.txt", "walk.json"):
        rec, folder = _upload(tmp_path, [(name, WALK.read_bytes())], fps=10.0)
        sk = load_recording(folder).skeleton
        np.testing.assert_allclose(sk.t, want.t, atol=1e-12)
        np.testing.assert_allclose(sk.orientations, want.orientations, atol=1e-12)
        # a 10 Hz frame clock: frame k holds the samples with t in [k / 10, (k + 1) / 10)
        assert rec.fps == 10.0 and rec.frame_count == int(want.t[-1] * 10) + 1
        part = segment_skeleton(rec, Segment("other", 3, 5))
        inside = (want.t >= 0.3 - 1e-9) & (want.t < 0.5 - 1e-9)
        np.testing.assert_array_equal(part.t, want.t[inside])


def test_joint_positions_in_csv_and_npy_with_a_joint_map(tmp_path) -> None:
    joints = JOINT_MAPS["coco17"].joints
    pos = np.random.default_rng(0).normal(size=(40, len(joints), 3))
    head = ",".join(["t"] + [f"{j}_{a}" for j in joints for a in "xyz"])
    rows = [",".join([repr(0.5 + k / 25)] + [repr(float(v)) for v in pos[k].ravel()])
            for k in range(40)]
    rec, _ = _upload(tmp_path, [("pose.csv", "\n".join([head, *rows]).encode())],
                     motion=MotionOptions(joint_map="coco17", unit="cm"), path_joint="r_wrist")
    assert rec.fps == 25.0 and rec.skeleton.t[0] == 0.0  # the times start at frame 0
    np.testing.assert_allclose(rec.position, pos[:, joints.index("right_wrist")] / 100)
    f = tmp_path / "p.npy"
    np.save(f, pos * 1000)
    rec, _ = _upload(tmp_path, [("p.npy", f.read_bytes())], fps=50.0,
                     motion=MotionOptions(joint_map="coco17", unit="mm"))
    assert rec.fps == 50.0 and rec.skeleton.rate == pytest.approx(50.0)
    np.testing.assert_allclose(rec.position, pos[:, [11, 12]].mean(axis=1), atol=1e-12)  # hips


@pytest.mark.parametrize(("files", "motion", "fps", "words"), [
    ([("a.bvh", body_bvh().encode())], MotionOptions(), None, r"needs \['unit'\]"),
    ([("a.bvh", body_bvh(nan_at=7).encode())], MotionOptions(unit="cm"), None,
     "frame 7 has NaN or inf in joint 'LeftLeg'"),
    ([("a.bvh", body_bvh().replace("LeftHand", "LeftPalm").encode())], MotionOptions(unit="cm"),
     None, "joint 'l_wrist' is missing"),
    ([("a.bvh", body_bvh(frame_time=1 / 2000).encode())], MotionOptions(unit="cm"), None,
     "over 1000 Hz"),
    ([("a.txt", WALK.read_bytes())], MotionOptions(joint_map="coco17"), None, "does not take"),
    ([("a.bvh", body_bvh().encode()), ("b.txt", WALK.read_bytes())], MotionOptions(unit="cm"),
     None, "comes alone"),
    ([("p.npy", b"\x93NUMPY")], MotionOptions(joint_map="coco17"), None, r"needs \['rate'\]"),
    ([("t.csv", b"t,x\n0,1\n1,2\n")], MotionOptions(unit="cm"), None, "describe a motion file"),
    ([("a.txt", WALK.read_bytes())], MotionOptions(), 2000.0, "must be in"),
])
def test_bad_motion_uploads_are_refused_and_leave_nothing(tmp_path, files, motion, fps,
                                                          words) -> None:
    (tmp_path / "uploads").mkdir()
    with pytest.raises((InvalidData, RecordingFormatError), match=words):
        _upload(tmp_path, files, fps=fps, motion=motion)
    assert list((tmp_path / "uploads").iterdir()) == []
    assert list((tmp_path / "staging").iterdir()) == []
