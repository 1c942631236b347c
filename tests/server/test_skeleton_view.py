"""The studio's skeleton view: the person's joints drawn where the stream puts them."""

from __future__ import annotations

import numpy as np
import pytest
import viser

from core.motion import REQUIRED_JOINTS, check_stream
from server.studio.skeleton_view import DEMO_BAY, SkeletonView, bone_segments, stream_at
from tests.conftest import free_port


def _stream():
    joints = ("pelvis", *REQUIRED_JOINTS)
    t = np.arange(11) / 10.0
    base = np.random.default_rng(0).normal(size=(len(joints), 3)) * 0.3 + [0, 0, 1.0]
    pos = base[None] + np.linspace(0, 1, 11)[:, None, None] * [0.5, 0.0, 0.0]
    return check_stream(t, pos, joints)


def test_stream_at_interpolates_between_samples_and_clamps() -> None:
    s = _stream()
    np.testing.assert_allclose(stream_at(s, 0.05), 0.5 * (s.positions[0] + s.positions[1]))
    np.testing.assert_allclose(stream_at(s, -1.0), s.positions[0])
    np.testing.assert_allclose(stream_at(s, 9.0), s.positions[-1])


def test_bones_join_the_joints_the_stream_has() -> None:
    s = _stream()
    points, left = bone_segments(s, s.positions[0])
    knee, ankle = s.joints.index("l_knee"), s.joints.index("l_ankle")
    pairs = {(tuple(a), tuple(b)) for a, b in points}
    assert (tuple(s.positions[0, knee]), tuple(s.positions[0, ankle])) in pairs
    # 2 pelvis-hip, 4 leg, 4 arm bones and the shoulder and hip lines; no neck in this stream
    assert len(points) == len(left) == 12


@pytest.fixture
def server():
    srv = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield srv
    srv.stop()


def test_the_view_poses_the_joints_in_its_bay_on_the_floor(server) -> None:
    s = _stream()
    view = SkeletonView(server)
    view.show(s)
    drawn = view.pose(0.5)
    expected = stream_at(s, 0.5)
    shift = drawn - expected  # one offset for every joint: the skeleton is moved, not bent
    np.testing.assert_allclose(shift, np.broadcast_to(shift[0], shift.shape), atol=1e-12)
    first = view.pose(0.0)
    assert first[:, 2].min() == pytest.approx(0.0)  # the lowest joint on the bay's floor
    pelvis = s.joints.index("pelvis")
    np.testing.assert_allclose(first[pelvis, :2], 0.0, atol=1e-12)
    handle = server.scene.get_handle_by_name("/demonstration")
    assert handle is not None and tuple(handle.position) == DEMO_BAY
    view.clear()
    assert server.scene.get_handle_by_name("/demonstration") is None
