"""The liquid transfer from a recorded hand path: placement, the check, a run to done."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from core.config import make_config
from core.errors import InvalidData, InvalidParameter
from core.experiments.liquid import (
    CUP_WORKSPACE,
    TASK_VIA_POINTS,
    LiquidConfig,
    LiquidTask,
    check_demonstration,
    demonstration,
    place_hand_path,
    run_liquid,
)
from core.experiments.registry import load_experiment
from core.io import Segment
from core.sim.cup_arm import CupArm
from core.trajectory import arc_length
from tests.experiments.recordings import carry_path, min_jerk, write_recording

SMALL = {"plant.path_steps": 1000, "costs.cost_steps": 50, "costs.settle_steps": 10}


def _config(rec, **values) -> LiquidConfig:
    return make_config(LiquidConfig, {**SMALL, "demonstration.recording": rec.id,
                                      "demonstration.path": str(rec.path), **values})


def _placed(rec, **values):
    cfg = _config(rec, **values)
    return place_hand_path(rec, Segment(rec.task, 0, rec.frame_count), cfg.hand_path)


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("recordings")


@pytest.fixture(scope="module")
def carry(root):
    return write_recording(root, "carry-01", *carry_path())


def test_the_workspace_box_is_reachable_with_the_cup_upright():
    # the rule fits paths into this box: the arm must reach all of it (a 10 cm grid here,
    # faces and corners included)
    arm = CupArm()
    axes = [np.linspace(lo, hi, int(np.ceil((hi - lo) / 0.1)) + 1) for lo, hi in CUP_WORKSPACE]
    for p in np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3):
        res = arm.ik(p[None], iterations=40, damping=1e-8, tol=1e-16)
        assert res.position_error[0] < 1e-5 and res.orientation_error[0] < 1e-5, p


def test_the_path_starts_on_the_tray_and_keeps_its_shape(carry):
    placed = _placed(carry)
    assert placed.scale == 1.0  # it fits: a 0.5 m carry keeps its size
    np.testing.assert_allclose(placed.y[0], TASK_VIA_POINTS[0], atol=1e-12)
    lo, hi = np.asarray(CUP_WORKSPACE).T
    assert np.all(placed.y >= lo) and np.all(placed.y <= hi)
    # a translation: the placed path is the (smoothed) hand path moved, distances kept
    raw = carry.position[placed.sample]
    moved = raw + (placed.y[0] - raw[0])
    assert np.abs(placed.y - moved).max() < 3e-3  # smoothing removes the 0.3 mm noise only


def test_a_large_path_is_shrunk_until_it_touches_the_workspace(root):
    t, p = carry_path(size=2.0, seed=1)
    rec = write_recording(root, "carry-big", t, p)
    placed = _placed(rec)
    assert 0.0 < placed.scale < 1.0
    lo, hi = np.asarray(CUP_WORKSPACE).T
    slack = np.minimum(placed.y - lo, hi - placed.y)
    assert slack.min() > -1e-12 and slack.min() < 1e-9  # inside, and touching the box
    fixed = _placed(rec, **{"hand_path.scale": 0.25})
    assert fixed.scale == 0.25
    np.testing.assert_allclose(np.ptp(fixed.y, axis=0) / np.ptp(placed.y, axis=0),
                               0.25 / placed.scale, rtol=1e-9)


def test_the_still_ends_are_cut_and_the_duration_is_the_motions(carry):
    placed = _placed(carry)
    # reference: the noise-free carry leaves 5 mm around its start and enters 5 mm around its
    # end at these times (the rests and the min-jerk law's slowest parts are cut)
    t, clean = carry_path(noise=0.0)
    leave = t[np.argmax(np.linalg.norm(clean - clean[0], axis=1) > 0.005)]
    arrive = t[np.flatnonzero(np.linalg.norm(clean - clean[-1], axis=1) > 0.005)[-1]]
    assert carry.t[placed.sample[0]] == pytest.approx(leave, abs=0.03)
    assert carry.t[placed.sample[-1]] == pytest.approx(arrive, abs=0.03)
    assert placed.t[-1] == pytest.approx(arrive - leave, abs=0.05)
    assert _placed(carry, **{"hand_path.rest_radius": 0.0}).t[-1] == pytest.approx(t[-1])


def test_an_uploaded_hand_path_drives_a_small_run_to_done(carry):
    cfg = _config(carry, trials=1, seed=2, **{"learner.iterations": 7})
    check_demonstration(cfg, carry)
    task = LiquidTask(cfg)
    assert task.placed is not None
    # the AL-DMP reproduces the demonstration's duration (within 0.5 %) and its path
    trials = task.simulate(task.theta0[None])
    assert abs(trials.duration[0] - task.placed.t[-1]) < 0.005 * task.placed.t[-1]
    _, sigma, _ = arc_length(task.placed.t, task.placed.y)
    ref = np.stack([np.interp(task.sigma, sigma, task.placed.y[:, j]) for j in range(3)], 1)
    assert np.abs(task.path - ref).max() < 3e-3
    res = run_liquid(cfg)
    assert not res.cancelled and res.final_duration.shape == (1,)
    assert res.demonstration["source"] == "recording"
    assert res.demonstration["recording"] == "carry-01"
    assert res.initial_duration == pytest.approx(task.placed.t[-1], rel=0.005)
    # the handed-over policy is a dry trial no longer than the demonstration's own
    assert not res.final_spilled[0]
    assert res.final_duration[0] <= res.initial_duration + 1e-9


def test_a_path_out_of_reach_is_refused_naming_its_first_unreachable_point(root):
    t = np.arange(0.0, 6.0, 0.01)
    s = min_jerk(t / 6.0)
    hand = np.stack([0.2 + 0.8 * s, 0.5 + 0.0 * s, 1.0 + 0.0 * s], axis=1)  # 0.8 m along x
    rec = write_recording(root, "reach-far", t, hand)
    check_demonstration(_config(rec), rec)  # fitted into the reach: fine
    cfg = _config(rec, **{"hand_path.scale": 1.0})  # kept at full size: beyond the arm
    with pytest.raises(InvalidData, match="cannot carry the cup upright") as info:
        check_demonstration(cfg, rec)
    msg = str(info.value)
    k = int(re.search(r"sample (\d+)", msg).group(1))
    time = float(re.search(r"t = ([0-9.]+) s", msg).group(1))
    assert time == pytest.approx(t[k], abs=1e-3)
    assert f"({hand[k, 0]:.3f}, {hand[k, 1]:.3f}, {hand[k, 2]:.3f})" in msg
    # an independent look at that point: placed 0.72 + (x - 0.2), it is past the reach with
    # the cup upright, while the path 3 cm earlier is not
    arm = CupArm()
    tray = np.asarray(TASK_VIA_POINTS[0])
    for back, reachable in ((0.03, True), (0.0, False)):
        point = tray + hand[k] - hand[0] - [back, 0.0, 0.0]
        res = arm.ik(point[None], iterations=400, damping=1e-8, tol=1e-16)
        assert (res.position_error[0] < 1e-5) == reachable, (back, res.position_error[0])


def test_unusable_segments_are_refused_with_the_reason(root):
    t = np.arange(0.0, 3.0, 0.01)
    flat = write_recording(root, "flat-2d", t, np.stack([t, t], axis=1))
    with pytest.raises(InvalidData, match="3-D hand path"):
        check_demonstration(_config(flat), flat)
    still = write_recording(root, "still", t, np.full((t.size, 3), 0.5))
    with pytest.raises(InvalidData, match="never moves"):
        check_demonstration(_config(still), still)
    s = min_jerk(t / 3.0)
    paused = np.stack([s, 0 * s, 0 * s], 1)
    paused[100:200] = paused[100]  # holds still for a second halfway
    halt = write_recording(root, "paused", t, paused)
    with pytest.raises(InvalidData, match="cannot encode the hand path"):
        check_demonstration(_config(halt, **{"hand_path.smoothing_hz": 0.0}), halt)
    with pytest.raises(InvalidData, match="below half the recording's rate"):
        check_demonstration(_config(halt, **{"hand_path.smoothing_hz": 60.0}), halt)
    with pytest.raises(InvalidParameter, match="hand_path.start"):
        make_config(LiquidConfig, {"hand_path.start": [1.5, 0.0, 0.2]})


def test_the_registry_names_the_check():
    assert load_experiment("liquid").check_demonstration is check_demonstration


def test_the_built_in_path_as_a_recording_gives_the_built_in_results(root):
    # the pipeline of a recording, with nothing to move, smooth or cut, reproduces the
    # built-in run number for number
    t, y = demonstration(np.asarray(TASK_VIA_POINTS), 10.0)
    rec = write_recording(root, "built-in", t, y, fps=100.0)
    run = {"trials": 1, "seed": 4, "learner.iterations": 7}
    recorded = run_liquid(_config(rec, **run, **{"hand_path.smoothing_hz": 0.0,
                                                "hand_path.rest_radius": 0.0}))
    built_in = run_liquid(make_config(LiquidConfig, {**SMALL, **run}))
    assert recorded.demonstration["scale"] == 1.0
    a, b = recorded.to_dict(), built_in.to_dict()
    for d in (a, b):
        for key in ("wall_s", "config", "demonstration"):
            d.pop(key)
        d["summary"].pop("wall_s")
    assert a == b
