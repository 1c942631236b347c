"""The embedded clips: each labelled segment is what its label says, checked on the data."""

from __future__ import annotations

import glob

import numpy as np
import pytest

from core.io import load_recording, segment_skeleton
from core.motion import read_deepmimic
from core.motion.examples import (
    MOTION_EXAMPLES,
    clip_path,
    examples_complete,
    write_motion_examples,
)


@pytest.fixture(scope="module")
def recs(tmp_path_factory):
    root = tmp_path_factory.mktemp("examples")
    return {load_recording(f).id: load_recording(f) for f in write_motion_examples(root)}, root


def _segment(recs, rid, action):
    rec = recs[0][rid]
    return segment_skeleton(rec, next(s for s in rec.labels if s.action == action))


def _planted(stream, i=0, j=None, tol=0.04):
    """Whether both toes stay within tol [m] (each coordinate) over samples [i, j)."""
    return all(np.ptp(stream.joint(t)[i:j], axis=0).max() < tol for t in ("l_toe", "r_toe"))


def test_the_squats_lower_or_raise_the_pelvis_with_the_feet_planted(recs) -> None:
    down = _segment(recs, "mocap-jump", "squat")
    assert _planted(down)
    assert down.joint("pelvis")[0, 2] - down.joint("pelvis")[:, 2].min() > 0.25
    up = _segment(recs, "mocap-getup", "squat")
    assert _planted(up)
    pelvis = up.joint("pelvis")[:, 2]
    assert pelvis[0] - pelvis.min() > 0.25 and pelvis.min() < 0.4 and pelvis[-1] > 0.85


def test_the_kick_and_the_step(recs) -> None:
    kick = _segment(recs, "mocap-kick", "kick")
    ankle = kick.joint("r_ankle")[:, 2]
    assert ankle.max() > 1.2 and ankle[0] < 0.12 and ankle[-1] < 0.12
    step = _segment(recs, "mocap-kick", "step")
    assert np.linalg.norm(step.joint("l_ankle")[-1] - step.joint("l_ankle")[0]) > 0.1


def test_the_punch_reaches_out(recs) -> None:
    punch = _segment(recs, "mocap-punch", "punch")
    reach = np.linalg.norm(punch.joint("r_wrist") - punch.joint("spine"), axis=1)
    assert reach[0] < 0.3 and reach.max() > 0.75


def test_no_clip_keeps_both_feet_planted_longer_than_the_getup_rise() -> None:
    longest = 0.0
    for f in glob.glob(str(clip_path("*"))):
        s = read_deepmimic(f)
        for i in range(s.frames):
            j = i + 1  # [i, j) is planted
            while j < s.frames and _planted(s, i, j + 1):
                j += 1
            longest = max(longest, s.t[j - 1] - s.t[i])
    assert longest == pytest.approx(1.067, abs=0.01)


def test_examples_are_written_once_and_say_where_they_come_from(recs) -> None:
    found, root = recs
    assert examples_complete(root) and set(found) == {e.id for e in MOTION_EXAMPLES}
    for e in MOTION_EXAMPLES:
        rec = found[e.id]
        assert f"humanoid3d_{e.clip}.txt" in rec.extra["source"] and "zlib" in rec.extra["source"]
        assert rec.fps == pytest.approx(rec.skeleton.rate, abs=0.01)
        assert rec.frame_count == rec.skeleton.frames  # one frame per sample
    before = {p: p.stat().st_mtime_ns for p in root.rglob("*.npz")}
    write_motion_examples(root)
    assert {p: p.stat().st_mtime_ns for p in root.rglob("*.npz")} == before
