"""Policy replays: the optional ``replay`` of the progress reports, its format and its cost."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from core.config import make_config
from core.errors import InvalidData, InvalidParameter
from core.experiments import replay as replay_module
from core.experiments.replay import Replay, frame_indices, replay_due
from core.experiments.via_point import ViaPointConfig, ViaPointTask, run_via_point

SMALL = make_config(ViaPointConfig, {"series": 1, "learner.iterations": 7,
                                     "learner.rollouts_per_iteration": 4, "learner.n_best": 4,
                                     "methods": ["directed"]})


def test_every_name_in_all_exists() -> None:
    for name in replay_module.__all__:
        assert hasattr(replay_module, name), name


def test_replays_come_on_the_first_every_kth_and_last_iteration() -> None:
    assert [i for i in range(1, 8) if replay_due(3, i, 7)] == [1, 3, 6, 7]
    assert not any(replay_due(0, i, 7) for i in range(1, 8))


@pytest.mark.parametrize("every", [-1, 1.5, True])
def test_a_bad_replay_every_is_refused(every) -> None:
    with pytest.raises(InvalidParameter, match="replay_every"):
        ViaPointConfig(replay_every=every)


def test_frames_keep_the_first_and_last_sample() -> None:
    idx = frame_indices(51, 26)
    assert idx[0] == 0 and idx[-1] == 50 and len(idx) == 26
    np.testing.assert_array_equal(frame_indices(3, 10), [0, 1, 2])


def test_without_replay_every_the_reports_stay_floats() -> None:
    rows = []
    run_via_point(SMALL, lambda step, m: rows.append(m))
    assert rows and all(isinstance(v, float) for m in rows for v in m.values())


def test_the_replay_is_the_updated_policy_path() -> None:
    rows = []
    result = run_via_point(replace(SMALL, replay_every=3),
                           lambda step, m: rows.append(m))
    sent = [m for m in rows if "replay" in m]
    assert [m["iteration"] for m in sent] == [1.0, 3.0, 6.0, 7.0]
    assert all(len(json.dumps(m["replay"])) < 4000 for m in sent)
    last = Replay.from_dict(sent[-1]["replay"])
    # the last iteration's policy is the learned one: its path is the result's q_after
    np.testing.assert_allclose(last.q, result.q_after[frame_indices(len(result.t), 26)],
                               atol=0.5e-4 + 1e-12)
    np.testing.assert_allclose(last.t, result.t[frame_indices(len(result.t), 26)], atol=1e-12)
    # the policy is the noise-free update: its cost is the reported policy cost
    task = ViaPointTask(SMALL)
    theta = result.method("directed").final_theta[0]
    assert task.costs(theta[None]).sum() == pytest.approx(sent[-1]["policy_cost"], rel=1e-12)


def test_a_replay_round_trips_and_bad_documents_are_refused() -> None:
    replay = Replay("g1", np.array([0.0, 0.2]), np.ones((2, 23)), base=np.r_[0, 0, 0.7, 1, 0, 0, 0])
    again = Replay.from_dict(json.loads(json.dumps(replay.to_dict())))
    np.testing.assert_array_equal(again.q, replay.q)
    np.testing.assert_array_equal(again.base, replay.base)
    with pytest.raises(InvalidData, match="keys"):
        Replay.from_dict({"robot": "g1", "t": [0.0]})
    with pytest.raises(InvalidData, match="t \\(F,\\) and q \\(F, J\\)"):
        Replay.from_dict({"robot": "g1", "t": [0.0, 1.0], "q": [[0.0]]})
    with pytest.raises(InvalidData, match="non-decreasing"):
        Replay("cup_arm", np.array([1.0, 0.0]), np.zeros((2, 7)))
    with pytest.raises(InvalidParameter, match="not one of"):
        Replay("robot", np.zeros(1), np.zeros((1, 2)))
