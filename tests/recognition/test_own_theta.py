"""Extraction without the object position: theta estimated per window by the PHMM's own EM."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidParameter
from core.recognition import (
    ActionModel,
    Background,
    extract_action,
    train_action_model,
)
from core.recognition.hypotheses import psm_hypotheses, select_hypotheses
from core.recognition.own_theta import score_at_own_theta, window_log_likelihood
from core.semantic.subsequence import score_subsequences
from core.trajectory.phmm import PHMM, estimate_theta, forward_log, sample_phmm
from tests.recognition.test_extraction import S, _action, _recording


@pytest.fixture(scope="module")
def reach() -> ActionModel:
    rng = np.random.default_rng(0)
    thetas = rng.uniform([0.3, -0.1, 0.0], [0.5, 0.1, 0.1], size=(20, 3))
    segments = [_action(rng, th) for th in thetas]
    frames = np.concatenate([_recording(rng)[0] for _ in range(10)])
    return train_action_model("reach", [e for _, e in segments], [x for x, _ in segments],
                              thetas, Background.fit(frames), n_psm_states=5, n_phmm_states=S,
                              n_iter=20)


def test_theta_estimated_on_a_recording_equals_the_planted_one(reach: ActionModel) -> None:
    """The reach ends at the object: theta is seen through the last states, whose means move
    one for one with it (1 cm noise, ~7 samples each), so the estimate lies within a few
    millimetres; 1 cm bounds every coordinate of 8 recordings."""
    rng = np.random.default_rng(4)
    errors = []
    for _ in range(8):
        x, events, theta, (s, e) = _recording(rng)
        found = extract_action(reach, events, x, None, refine="each")
        assert abs(found.start - s) <= 5 and abs(found.end - e) <= 5, (found.start, found.end, s, e)
        errors.append(np.abs(found.theta - theta).max())
        assert np.isfinite(found.log_likelihood) and np.isfinite(found.psm_score)
    assert max(errors) < 0.01, errors


def test_each_hypothesis_is_scored_at_its_own_estimate(reach: ActionModel) -> None:
    x, events, _, _ = _recording(np.random.default_rng(5))
    top = select_hypotheses(score_subsequences(reach.psm, events, reach.min_length,
                                               reach.max_length), 6, "distinct")
    own = score_at_own_theta(reach, x, top.starts, top.ends, "background")
    center = reach.thetas.mean(axis=0)
    for k, (s, e) in enumerate(zip(top.starts, top.ends, strict=True)):
        alone = estimate_theta(reach.phmm, x[s:e], starts=center[None], center=center,
                               final_state=True).theta
        np.testing.assert_allclose(own.thetas[k], alone)
        log_alpha, _ = forward_log(reach.phmm.startprob, reach.phmm.transmat,
                                   reach.phmm.log_emissions(x[s:e], alone))
        assert own.log_likelihood[k] == pytest.approx(log_alpha[-1, -1], rel=1e-12)
        g = reach.background_log_density(x[s:e], alone).sum()
        assert own.fair[k] == pytest.approx(log_alpha[-1, -1] - g, rel=1e-12)


def test_a_direction_no_state_depends_on_stays_at_the_center() -> None:
    """W's third column is zero: the sequence says nothing about theta_3."""
    rng = np.random.default_rng(6)
    w = np.zeros((3, 2, 3))
    w[:, :, :2] = rng.normal(size=(3, 2, 2))
    transmat = np.array([[0.9, 0.1, 0.0], [0.0, 0.9, 0.1], [0.0, 0.0, 1.0]])
    model = PHMM(np.eye(3)[0], transmat, w, rng.normal(size=(3, 2)), np.full((3, 2, 2), 0.0)
                 + 1e-3 * np.eye(2))
    theta = np.array([0.2, -0.1, 5.0])
    x, _ = sample_phmm(model, theta, 60, rng)
    est = estimate_theta(model, x, center=np.array([0.0, 0.0, 0.7]))
    assert est.theta[2] == pytest.approx(0.7, abs=1e-9)
    assert np.abs(est.theta[:2] - theta[:2]).max() < 0.05
    with pytest.raises(InvalidParameter, match="no information"):
        estimate_theta(model, x)


def test_window_log_likelihood_is_the_last_state_of_the_forward(reach: ActionModel) -> None:
    x, _, theta, (s, e) = _recording(np.random.default_rng(7))
    for lo, hi in ((s, e), (0, 30), (s - 20, e + 20)):  # a fit and two poor ones
        log_alpha, _ = forward_log(reach.phmm.startprob, reach.phmm.transmat,
                                   reach.phmm.log_emissions(x[lo:hi], theta))
        assert window_log_likelihood(reach, x[lo:hi], theta) == pytest.approx(
            log_alpha[-1, -1], rel=1e-12)


def test_climbing_from_each_hypothesis_ends_no_lower_than_from_the_winner(reach) -> None:
    rng = np.random.default_rng(9)
    for _ in range(4):
        x, events, theta, _ = _recording(rng)
        winner = extract_action(reach, events, x, theta, refine="winner")
        each = extract_action(reach, events, x, theta, refine="each")
        assert each.score >= winner.score - 1e-9 * abs(winner.score)
    with pytest.raises(InvalidParameter, match="refine"):
        extract_action(reach, events, x, theta, refine="all")


def test_chunked_top_windows_equal_the_one_pass_top(reach: ActionModel) -> None:
    rng = np.random.default_rng(10)
    events = np.concatenate([_recording(rng)[1] for _ in range(6)])
    one = psm_hypotheses(reach.psm, events, reach.min_length, reach.max_length, 30, "top")
    lengths = reach.max_length - reach.min_length + 1
    chunked = psm_hypotheses(reach.psm, events, reach.min_length, reach.max_length, 30, "top",
                             max_cells=97 * lengths)  # chunks of 97 starts, not a divisor
    np.testing.assert_array_equal(chunked.starts, one.starts)
    np.testing.assert_array_equal(chunked.ends, one.ends)
    np.testing.assert_array_equal(chunked.scores, one.scores)
    distinct = psm_hypotheses(reach.psm, events, reach.min_length, reach.max_length, 30,
                              "distinct", max_cells=97 * lengths)
    assert (distinct.starts[0], distinct.ends[0]) == (one.starts[0], one.ends[0])
