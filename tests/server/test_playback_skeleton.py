"""A motion capture in the studio's playback: the person's skeleton on the time cursor.

A motion recording (:func:`core.io.motion_recording`, the one uploads make) is written, loaded
back and played in a real viser server. At frame k the skeleton's joints in the scene must be
the capture's joints at time k / fps, in the recording's own coordinates: with a capture at
4x the frame rate that is the capture's sample 4k, read straight from the array; with a rate
that is no multiple, the samples around k / fps interpolated here with ``np.interp``. The
person walks 1 m/s, 33 mm a frame: a skeleton one frame off is far outside the tolerance.
"""

from __future__ import annotations

import numpy as np
import pytest
import viser

from core.io import load_recording, motion_recording, save_recording
from core.motion import REQUIRED_JOINTS, SkeletonStream
from server.studio.playback import SKELETON_ROOT, Playback
from tests.conftest import free_port

ATOL = 1.5e-3  # [m] viser keeps point clouds as float16 (half a step at 2-4 m); a frame is 33 mm


def _walk(rate: float, seconds: float = 2.0) -> SkeletonStream:
    """A person walking +x at 1 m/s, arms swinging, 1 m off the origin in y."""
    joints = ("pelvis", *REQUIRED_JOINTS)
    t = np.arange(int(seconds * rate) + 1) / rate
    rng = np.random.default_rng(4)
    base = rng.normal(size=(len(joints), 3)) * 0.2 + [0.0, 1.0, 1.0]
    swing = np.sin(2 * np.pi * t)[:, None, None] * rng.normal(size=(1, len(joints), 3)) * 0.1
    pos = base[None] + t[:, None, None] * [1.0, 0.0, 0.0] + swing
    return SkeletonStream(t, pos, joints, None)


@pytest.fixture
def playback():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    pb = Playback(server)
    yield pb, server
    pb.stop()
    server.stop()


def _load(tmp_path, stream: SkeletonStream, fps: float):
    rec = motion_recording(stream, rec_id="walk-000", task="walk", fps=fps)
    save_recording(tmp_path, rec)
    return load_recording(tmp_path / rec.id)


def test_the_skeleton_at_frame_k_is_the_capture_at_k_over_fps(playback, tmp_path) -> None:
    pb, server = playback
    rec = _load(tmp_path, _walk(rate=120.0), fps=30.0)
    pb.load(rec)
    joints = server.scene.get_handle_by_name(f"{SKELETON_ROOT}/joints")
    assert joints is not None and server.scene.get_handle_by_name("/recording/table") is None
    for k in (0, 7, 31, rec.frame_count - 1):
        pb.seek(k)
        np.testing.assert_allclose(joints.points, rec.skeleton.positions[4 * k], atol=ATOL,
                                   err_msg=f"frame {k}")


def test_between_samples_the_skeleton_is_interpolated(playback, tmp_path) -> None:
    pb, server = playback
    rec = _load(tmp_path, _walk(rate=50.0), fps=30.0)  # frame k at k/30 s: between samples
    pb.load(rec)
    joints = server.scene.get_handle_by_name(f"{SKELETON_ROOT}/joints")
    s = rec.skeleton
    for k in (1, 13, 44):
        pb.seek(k)
        want = np.stack([[np.interp(k / 30.0, s.t, s.positions[:, j, d]) for d in range(3)]
                         for j in range(len(s.joints))])
        np.testing.assert_allclose(joints.points, want, atol=ATOL, err_msg=f"frame {k}")
    assert np.ptp(np.asarray(joints.points)[:, 0]) > 0  # a skeleton, not a point


def test_a_recording_without_a_skeleton_removes_it(playback, tmp_path) -> None:
    from tests.server.conftest import make_recording
    pb, server = playback
    pb.load(_load(tmp_path, _walk(rate=120.0), fps=30.0))
    pb.load(make_recording("milk-00", "milk", frames=30, seed=0))
    assert server.scene.get_handle_by_name(f"{SKELETON_ROOT}/joints") is None
    assert server.scene.get_handle_by_name("/recording/table") is not None
