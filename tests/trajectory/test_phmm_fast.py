"""The scaled banded recursions equal the log-space ones; EM starts and what they recover."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from core.errors import InvalidData, InvalidParameter
from core.trajectory.phmm import (
    PHMM,
    posteriors,
    posteriors_log,
    random_phmm,
    sample_phmm,
    scaled_forward,
    scaled_log_likelihood,
    segment_alignment,
    train_phmm,
    training_set,
    w_correlation,
)
from core.trajectory.phmm.alignment import best_segmentations
from core.trajectory.phmm.forward import backward_log, forward_log


def _models(rng: np.random.Generator) -> list[PHMM]:
    left_right = random_phmm(rng, n_states=6, n_dims=3, n_params=2)
    transmat = rng.dirichlet(np.ones(6), size=6)
    ergodic = PHMM(np.full(6, 1 / 6), transmat, left_right.W, left_right.b, left_right.covars,
                   "ergodic")
    return [left_right, ergodic]


@pytest.mark.parametrize("length", [1, 2, 63, 64, 65, 300])
def test_scaled_forward_equals_the_log_space_forward(length: int) -> None:
    rng = np.random.default_rng(10)
    for model in _models(rng):
        theta = rng.uniform(-0.2, 0.2, size=2)
        x, _ = sample_phmm(model, theta, length, rng)
        log_emis = model.log_emissions(x, theta)
        log_alpha, ll = forward_log(model.startprob, model.transmat, log_emis)
        out = scaled_forward(model.startprob, model.transmat, log_emis)
        assert out is not None and out.exact()
        with np.errstate(divide="ignore"):
            ours = np.log(out.alpha) + out.log_scale[:, None]
        near = log_alpha > log_alpha.max(axis=1, keepdims=True) - 500  # zeros of pi, A: -inf
        np.testing.assert_allclose(ours[near], log_alpha[near], rtol=0, atol=1e-9)
        assert scaled_log_likelihood(model.startprob, model.transmat, log_emis) == \
            pytest.approx(ll, rel=0, abs=1e-9)


@pytest.mark.parametrize("final_state", [False, True])
@pytest.mark.parametrize("length", [1, 5, 130])
def test_scaled_posteriors_equal_the_log_space_posteriors(length: int, final_state: bool) -> None:
    rng = np.random.default_rng(11)
    for model in _models(rng):
        theta = rng.uniform(-0.2, 0.2, size=2)
        x, _ = sample_phmm(model, theta, length, rng)
        if final_state and model.topology == "left-right" and length < model.n_states:
            with pytest.raises(InvalidData, match="ends in the last state"):
                posteriors(model, x, theta, final_state)
            continue
        gamma, xi, ll = posteriors(model, x, theta, final_state)
        gamma_ref, xi_ref, ll_ref = posteriors_log(model, x, theta, final_state)
        np.testing.assert_allclose(gamma, gamma_ref, rtol=0, atol=1e-9)
        np.testing.assert_allclose(xi, xi_ref, rtol=1e-9, atol=1e-9)
        assert ll == pytest.approx(ll_ref, rel=0, abs=1e-8)
        if final_state and length > 1:  # the paths end in the last state
            assert gamma[-1, -1] == pytest.approx(1.0)
            assert ll == pytest.approx(model.log_likelihood(x, theta, final_state=True))


def test_a_sequence_far_below_the_best_state_per_frame_is_still_exact() -> None:
    """A two-state reach played backwards: its first frame is 5000 nats off state 0, where
    every path must start, so each block is rescaled from its first row."""
    rng = np.random.default_rng(12)
    transmat = np.array([[0.9, 0.1], [0.0, 1.0]])
    model = PHMM(np.array([1.0, 0.0]), transmat, np.zeros((2, 1, 1)), np.array([[0.0], [1.0]]),
                 np.full((2, 1, 1), 1e-4))
    theta = np.zeros(1)
    x, _ = sample_phmm(model, theta, 40, rng)
    x = x[::-1].copy()
    log_emis = model.log_emissions(x, theta)
    assert log_emis[0, 1] - log_emis[0, 0] > 4000
    log_alpha, reference = forward_log(model.startprob, model.transmat, log_emis)
    assert model.log_likelihood(x, theta) == pytest.approx(reference, rel=1e-13)
    gamma, _, ll = posteriors(model, x, theta)
    beta = backward_log(model.transmat, log_emis)
    np.testing.assert_allclose(gamma, np.exp(log_alpha + beta - reference), atol=1e-12)
    assert ll == pytest.approx(reference, rel=1e-13)


def test_a_frame_no_state_can_emit_is_reported() -> None:
    log_emis = np.zeros((5, 2))
    log_emis[3] = -np.inf
    transmat = np.array([[0.5, 0.5], [0.0, 1.0]])
    assert scaled_forward(np.array([1.0, 0.0]), transmat, log_emis) is None
    log_emis[3, 0] = 0.0
    log_emis[4] = [-np.inf, 0.0]  # state 1 is reachable at frame 4: not a failure
    out = scaled_forward(np.array([1.0, 0.0]), transmat, log_emis)
    assert out is not None
    with np.errstate(divide="ignore"):
        ours = np.log(out.alpha) + out.log_scale[:, None]
    np.testing.assert_allclose(ours, forward_log(np.array([1.0, 0.0]), transmat, log_emis)[0])


def test_best_segmentations_equal_brute_force_over_cut_points() -> None:
    rng = np.random.default_rng(13)
    x = rng.normal(size=(9, 2))
    fits = best_segmentations(x, 3)
    for k, (rss, cuts) in enumerate(fits, start=1):
        best = np.inf
        for inner in itertools.combinations(range(1, 9), k - 1):
            edges = [0, *inner, 9]
            best = min(best, sum(((x[a:b] - x[a:b].mean(0)) ** 2).sum()
                                 for a, b in zip(edges, edges[1:], strict=False)))
        assert rss == pytest.approx(best, rel=1e-12)
        assert cuts[0] == 0 and cuts[-1] == 9 and len(cuts) == k + 1


def test_segment_start_finds_the_pieces_of_a_sequence_that_stops_early() -> None:
    rng = np.random.default_rng(14)
    levels = np.array([[0.0, 0.0], [0.3, 0.1], [0.5, -0.2], [0.9, 0.0], [1.2, 0.4]])
    full = np.repeat(levels, [20, 15, 30, 10, 25], axis=0)
    short = np.repeat(levels[:3], [18, 17, 12], axis=0)
    seqs = [s + rng.normal(scale=0.01, size=s.shape) for s in (full, short)]
    gammas = segment_alignment(seqs, 5)
    want = np.repeat(np.arange(5), [20, 15, 30, 10, 25])
    assert gammas[0].argmax(axis=1).tolist() == want.tolist()
    assert gammas[1].argmax(axis=1).tolist() == np.repeat(np.arange(3), [18, 17, 12]).tolist()


@pytest.fixture(scope="module")
def known() -> tuple[PHMM, list[np.ndarray], np.ndarray]:
    """A known PHMM (seed 3 of the development seeds 0-9) and 20 sequences, some cut short."""
    rng = np.random.default_rng(3)
    true = random_phmm(rng)
    seqs, thetas = training_set(true, rng)
    return true, seqs, thetas


def test_restarts_never_end_below_a_single_start(known) -> None:
    _, seqs, thetas = known
    single = train_phmm(seqs, thetas, 8, n_iter=40, starts=("equal",))
    many = train_phmm(seqs, thetas, 8, n_iter=40, restarts=2, rng=np.random.default_rng(0))
    assert many.start_kinds == ("equal", "segments", "random", "random")
    assert many.start_objectives[0] == single.objective[-1]  # the same single start inside
    assert many.objective[-1] >= single.objective[-1]
    assert many.objective[-1] == np.nanmax(many.start_objectives)


def test_training_recovers_w_when_sequences_stop_before_the_last_states(known) -> None:
    true, seqs, thetas = known
    last = true.n_states - 1
    fit = train_phmm(seqs, thetas, 8, n_iter=200)
    assert w_correlation(fit.model, true) >= 0.95
    gamma_last = [posteriors(fit.model, x, th)[0][:, last].max() for x, th in
                  zip(seqs, thetas, strict=True)]
    assert min(gamma_last) < 0.5 < max(gamma_last)  # not every sequence reaches the last state
    stuck = train_phmm(seqs, thetas, 8, n_iter=200, starts=("equal",))
    assert stuck.objective[-1] < fit.objective[-1] - 100.0  # the equal split alone is stuck


def test_bad_starts_are_refused(known) -> None:
    _, seqs, thetas = known
    with pytest.raises(InvalidParameter, match="starts"):
        train_phmm(seqs, thetas, 8, starts=("kmeans",))
    with pytest.raises(InvalidParameter, match="rng"):
        train_phmm(seqs, thetas, 8, restarts=2)
    with pytest.raises(InvalidParameter, match="restarts"):
        train_phmm(seqs, thetas, 8, restarts=-1, rng=np.random.default_rng(0))
