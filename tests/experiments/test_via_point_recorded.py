"""The via-point task from a recorded hand path: placement, IK, the check, a run to done."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.config import make_config
from core.errors import InvalidData, InvalidParameter
from core.experiments.registry import load_experiment
from core.experiments.via_point import (
    ViaPointConfig,
    ViaPointTask,
    check_demonstration,
    run_via_point,
)
from core.sim.planar_arm import tip_positions
from tests.experiments.recordings import min_jerk, write_recording


def _reach(duration: float = 1.2, rate: float = 100.0) -> tuple[np.ndarray, np.ndarray]:
    """A hand sweeping an arc on a table (x, y) in its own frame, z nearly constant [m]."""
    t = np.arange(0.0, duration + 1e-9, 1.0 / rate)
    s = min_jerk(t / duration)
    phi = np.pi * (0.1 + 0.6 * s)
    return t, np.stack([2.0 + 0.3 * np.cos(phi), -1.0 + 0.3 * np.sin(phi), 0.8 + 0.01 * s], 1)


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("recordings")


@pytest.fixture(scope="module")
def sweep(root):
    return write_recording(root, "sweep-01", *_reach(), task="via_point")


def _config(rec, **values) -> ViaPointConfig:
    return make_config(ViaPointConfig, {"demonstration.recording": rec.id,
                                        "demonstration.path": str(rec.path),
                                        "costs.via_point": [0.55, 0.45], **values})


def test_the_first_policy_follows_the_placed_hand_path(sweep):
    cfg = _config(sweep)
    task = ViaPointTask(cfg)
    placed = task.placed
    assert placed is not None and placed.scale == 1.0  # a 0.6 m arc fits: its size is kept
    # placed by the rule: the arc moved so its bounding box is centred on (0.4, 0.3) m
    box_mid = 0.5 * (placed.x.min(0) + placed.x.max(0))
    np.testing.assert_allclose(box_mid, [0.4, 0.3], atol=1e-12)
    hand = np.stack([np.interp(placed.t, sweep.t, sweep.position[:, j]) for j in range(2)], 1)
    np.testing.assert_allclose(placed.x - placed.x[0], hand - hand[0], atol=1e-12)
    np.testing.assert_allclose(np.diff(placed.t), cfg.dmp.dt, atol=1e-12)  # the DMP's grid
    # the IK's joint path puts the tip on it; the DMP starts and ends there
    np.testing.assert_allclose(tip_positions(placed.q), placed.x, atol=1e-9)
    assert task.dmp.tau == pytest.approx(sweep.t[-1])
    q0, _ = task.joints(task.theta0[None])
    tip = tip_positions(q0[0])
    ref = np.stack([np.interp(task.t, sweep.t, placed.scale * sweep.position[:, j]
                              + placed.offset[j]) for j in range(2)], 1)
    np.testing.assert_allclose(tip[0], ref[0], atol=1e-9)
    # five basis functions per joint follow the demonstrated sweep to a few millimetres
    assert np.sqrt(np.mean(np.sum((tip - ref) ** 2, axis=1))) < 0.005


def test_an_uploaded_hand_path_drives_a_small_run_to_done(sweep):
    cfg = _config(sweep, series=1, seed=3, **{"learner.iterations": 12, "costs.via_time": 0.6})
    check_demonstration(cfg, sweep)
    res = run_via_point(cfg)
    assert not res.cancelled
    assert res.demonstration["source"] == "recording"
    assert res.demonstration["recording"] == "sweep-01"
    task = ViaPointTask(cfg)
    before = task.via_distance(task.theta0)
    directed = res.method("directed")
    # the first policy is the demonstration, which misses the user's via point; learning
    # brings the tip to it at the user's time
    assert before > 0.05
    assert directed.via_distance[0] < 0.2 * before
    np.testing.assert_array_equal(res.q_before, task.joints(task.theta0[None])[0][0])


def test_a_3d_path_uses_the_named_plane(root):
    t, p = _reach()
    rec = write_recording(root, "sweep-xz", t, p[:, [0, 2, 1]], task="via_point")  # y <-> z
    placed = ViaPointTask(_config(rec, **{"hand_path.plane": "xz"})).placed
    flat = ViaPointTask(_config(write_recording(root, "sweep-xy", t, p, task="via_point"))).placed
    np.testing.assert_allclose(placed.x, flat.x, atol=1e-12)


def test_a_large_path_is_shrunk_into_the_disc(root):
    t, p = _reach()
    rec = write_recording(root, "sweep-big", t, 5.0 * p, task="via_point")
    placed = ViaPointTask(_config(rec)).placed
    assert placed.scale < 1.0
    far = np.linalg.norm(placed.x - [0.4, 0.3], axis=1).max()
    assert far == pytest.approx(0.35, rel=1e-9)  # touches the disc of the rule


def test_unusable_segments_are_refused_with_the_reason(root, sweep):
    with pytest.raises(InvalidData, match="after the demonstration's end"):
        check_demonstration(_config(sweep, **{"costs.via_time": 2.0}), sweep)
    t = np.arange(0.0, 1.0, 0.01)
    line = write_recording(root, "line-1d", t, t[:, None], task="via_point")
    with pytest.raises(InvalidData, match="2-D hand path"):
        check_demonstration(_config(line), line)
    still = write_recording(root, "still", t, np.zeros((t.size, 3)), task="via_point")
    with pytest.raises(InvalidData, match="does not move"):
        check_demonstration(_config(still), still)
    t_long = np.arange(0.0, 12.0, 0.01)
    long = write_recording(root, "long", t_long, np.stack([t_long, t_long], 1), task="via_point")
    with pytest.raises(InvalidData, match="lasts 11.99 s"):
        check_demonstration(_config(long), long)
    with pytest.raises(InvalidParameter, match="out of the arm's reach"):
        make_config(ViaPointConfig, {"costs.via_point": [0.9, 0.9]})
    with pytest.raises(InvalidParameter, match="hand_path"):
        make_config(ViaPointConfig, {"hand_path.centre": [0.6, 0.4], "hand_path.radius": 0.3})


def test_the_registry_names_the_check():
    assert load_experiment("via-point").check_demonstration is check_demonstration


def test_without_a_demonstration_the_first_policy_is_the_built_in_one():
    task = ViaPointTask(make_config(ViaPointConfig, {}))
    assert task.placed is None and not task.theta0.any()
    assert task.dmp.tau == 0.5
