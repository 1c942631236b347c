"""The studio replays a run's policy on its robot: the scene nodes sit where MuJoCo puts them.

References: a separate ``MjData`` posed by joint name (the arm's own ``PlanarArm``, the G1's
``Humanoid.qpos_from_joints``) and, for the planar arm, the numpy forward kinematics
``link_points``; the studio's nodes are read back from the viser scene.
"""

from __future__ import annotations

import json
import time

import mujoco
import numpy as np
import pytest
import viser
from fastapi.testclient import TestClient

from core.errors import InvalidParameter
from core.experiments.replay import Replay, cup_arm_replay
from core.sim.cup_arm import CUP_ARM_JOINTS, CupArm
from core.sim.humanoid import Humanoid
from core.sim.planar_arm import PlanarArm, link_points
from server.app import create_app
from server.studio.policy_replay import PolicyReplay, interpolate
from tests.conftest import free_port
from tests.server.test_runs_api import _sse

CONFIG = {"series": 1, "replay_every": 2,
          "learner": {"iterations": 6, "rollouts_per_iteration": 4, "n_best": 4}}


def _node_pose(server: viser.ViserServer, name: str) -> tuple[np.ndarray, np.ndarray]:
    handle = server.scene.get_handle_by_name(name)
    assert handle is not None, f"no scene node {name}"
    return np.array(handle.position, float), np.array(handle.wxyz, float)  # copies


def _mujoco_poses(model: mujoco.MjModel, qpos: np.ndarray) -> mujoco.MjData:
    data = mujoco.MjData(model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(model, data)
    return data


def _same_rotation(a: np.ndarray, b: np.ndarray) -> bool:
    return bool(min(np.abs(a - b).max(), np.abs(a + b).max()) < 1e-9)


@pytest.fixture
def finished_run(settings, embedded):
    """A via-point run started over REST, streamed to its end, followed by the studio."""
    app = create_app(settings.replace(recordings_dir=embedded))
    with TestClient(app) as client:
        run_id = client.post("/api/runs", json={"experiment": "via-point", "config": CONFIG}
                             ).json()["id"]
        events = _sse(client, run_id)
        yield client, app.state.studio, run_id, events


def test_the_stream_and_the_run_carry_small_replays(finished_run) -> None:
    client, _, run_id, events = finished_run
    assert events[-1]["data"]["status"] == "done"
    progress = [e["data"] for e in events if e["event"] == "progress"]
    assert [p["step"] for p in progress] == list(range(1, 2 * CONFIG["learner"]["iterations"] + 1))
    with_replay = [p for p in progress if "replay" in p]
    assert [p["iteration"] for p in with_replay] == [1.0, 2.0, 4.0, 6.0] * 2
    assert max(len(json.dumps(p["replay"])) for p in with_replay) < 4000  # a few KB
    run = client.get(f"/api/runs/{run_id}").json()
    assert run["status"] == "done" and "replay" in run["metrics"]
    q_after = np.asarray(run["result"]["q_after"])
    last = Replay.from_dict(with_replay[-1]["replay"])  # series 0 of the last method
    np.testing.assert_allclose(last.q[-1], q_after[-1], atol=1e-4)
    np.testing.assert_allclose(last.q[0], q_after[0], atol=1e-4)


def test_the_replayed_arm_is_posed_as_mujoco_and_numpy_kinematics(finished_run) -> None:
    _, studio, run_id, events = finished_run
    learn = studio.learn_tab
    sent = Replay.from_dict([e["data"] for e in events if "replay" in e["data"]][-1]["replay"])
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and not (
            learn.run_id == run_id and learn.replay.replay is not None
            and np.array_equal(learn.replay.replay.q, sent.q)):
        time.sleep(0.05)
    assert learn.run_id == run_id, "the studio follows the run started over REST"
    np.testing.assert_array_equal(learn.replay.replay.q, sent.q)
    assert run_id in learn.replay_info.content
    arm = PlanarArm(sent.q.shape[1], 0.1)
    root = learn.replay.robot_root
    tips = []
    for k in (0, len(sent.t) // 2, len(sent.t) - 1):
        learn.replay.show_frame(k)
        reference = np.zeros(arm.mj_model.nq)
        for name, value in zip(arm.joint_names, sent.q[k], strict=True):
            reference[arm.mj_model.joint(name).qposadr[0]] = value
        data = _mujoco_poses(arm.mj_model, reference)
        points = link_points(sent.q[k], 0.1)
        for i in range(1, arm.n_links + 1):
            position, wxyz = _node_pose(studio.server, f"{root}/link{i}")
            np.testing.assert_allclose(position, data.body(f"link{i}").xpos, atol=1e-12)
            assert _same_rotation(wxyz, data.body(f"link{i}").xquat)
            np.testing.assert_allclose(position[:2], points[i - 1], atol=1e-12)
        tips.append(_node_pose(studio.server, f"{root}/link{arm.n_links}")[0])
    assert np.linalg.norm(tips[0] - tips[-1]) > 0.3, "the arm moves between the first and last"


def test_a_playing_replay_moves_its_nodes_over_time(finished_run) -> None:
    _, studio, _, _ = finished_run
    replay = studio.learn_tab.replay
    replay.show_frame(0)
    replay.playing = True
    name = f"{replay.robot_root}/link10"
    seen = set()
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline and len(seen) < 5:
        seen.add(tuple(np.round(_node_pose(studio.server, name)[0], 6)))
        time.sleep(0.05)
    assert len(seen) >= 5, "the tip should pass through several poses while playing"


@pytest.fixture
def bare_replay():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    player = PolicyReplay(server)
    yield server, player
    server.stop()


def test_a_g1_replay_poses_the_humanoid_as_its_own_qpos(bare_replay) -> None:
    server, player = bare_replay
    h = Humanoid()
    stance = h.stance_joints()
    q = np.stack([stance, stance + 0.3 * (np.arange(23) % 2 - 0.5)])
    base = h.standing_qpos(stance)[:7]
    replay = Replay("g1", np.array([0.0, 1.0]), q, base=base)
    player.show(replay)
    player.show_frame(1)
    data = _mujoco_poses(h.model, h.qpos_from_joints(q[1], base[:3], base[3:]))
    for b in (h.model.body("pelvis").id, h.model.body("l_ankle_roll_link").id,
              h.model.body("r_elbow_roll_link").id):
        name = f"{player.robot_root}/{h.model.body(b).name}"
        position, wxyz = _node_pose(server, name)
        np.testing.assert_allclose(position, data.xpos[b], atol=1e-12)
        assert _same_rotation(wxyz, data.xquat[b])


def test_a_cup_arm_replay_carries_the_cup_along_its_path(bare_replay) -> None:
    server, player = bare_replay
    sigma = np.linspace(0.0, 1.0, 101)
    path = np.stack([0.7 + 0.0 * sigma, -0.3 + 0.6 * sigma, 0.2 + 0.1 * np.sin(np.pi * sigma)], 1)
    arm = CupArm()
    replay = cup_arm_replay(3.0 * sigma**2, sigma, arm.ik(path).q)  # starts slowly
    player.show(replay)
    for k in (0, len(replay.t) - 1):
        player.show_frame(k)
        cup, _ = arm.cup_pose_mujoco(replay.q[k])
        reference = np.zeros(arm.model.nq)
        for name, value in zip(CUP_ARM_JOINTS, replay.q[k], strict=True):
            reference[arm.model.joint(name).qposadr[0]] = value
        data = _mujoco_poses(arm.model, reference)
        site = data.site("cup")
        body = arm.model.body(arm.model.site_bodyid[site.id]).name
        position, _ = _node_pose(server, f"{player.robot_root}/{body}")
        np.testing.assert_allclose(position, data.body(body).xpos, atol=1e-12)
        np.testing.assert_allclose(cup, path[0] if k == 0 else path[-1], atol=2e-3)


def test_interpolation_hits_frames_and_holds_outside() -> None:
    replay = Replay("cup_arm", np.array([0.0, 1.0, 3.0]), np.arange(21.0).reshape(3, 7))
    np.testing.assert_array_equal(interpolate(replay, 1.0), replay.q[1])
    np.testing.assert_allclose(interpolate(replay, 2.0), 0.5 * (replay.q[1] + replay.q[2]))
    np.testing.assert_array_equal(interpolate(replay, -1.0), replay.q[0])
    np.testing.assert_array_equal(interpolate(replay, 9.0), replay.q[2])


def test_a_replay_with_the_wrong_joint_count_is_refused(bare_replay) -> None:
    _, player = bare_replay
    with pytest.raises(InvalidParameter, match="needs 7 joints"):
        player.show(Replay("cup_arm", np.zeros(2), np.zeros((2, 5))))
    with pytest.raises(InvalidParameter, match="no replay"):
        player.show_frame(0)


def test_a_hidden_replay_bay_stays_hidden_when_the_next_replay_arrives(bare_replay) -> None:
    server, player = bare_replay
    sigma = np.linspace(0.0, 1.0, 21)
    path = np.stack([0.7 + 0.0 * sigma, -0.3 + 0.6 * sigma, 0.2 + 0.0 * sigma], 1)
    replay = cup_arm_replay(sigma, sigma, CupArm().ik(path).q)
    player.show(replay)
    player.show_frame(0)
    assert server.scene.get_handle_by_name(player.root).visible
    player.set_visible(False)
    assert not server.scene.get_handle_by_name(player.root).visible
    player.clear()
    player.show(replay)
    player.show_frame(0)  # the bay is drawn again: still hidden
    assert not server.scene.get_handle_by_name(player.root).visible
    player.set_visible(True)
    assert server.scene.get_handle_by_name(player.root).visible
