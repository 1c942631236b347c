"""Parametric HMM: EM monotonicity, Gaussian-HMM limit (hmmlearn), recovery of W, b and theta."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hmmlearn.hmm import GaussianHMM

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.trajectory.phmm import (
    PHMM,
    e_step,
    estimate_theta,
    forward_log,
    sample_phmm,
    train_phmm,
)

S, D, P = 4, 2, 2


def _true_model(rng: np.random.Generator, topology: str = "left-right") -> PHMM:
    """Well separated states along x; W drawn at random; stay probability 0.9 (10 samples)."""
    if topology == "left-right":
        transmat = np.diag(np.full(S, 0.9)) + np.diag(np.full(S - 1, 0.1), 1)
        transmat[-1, -1] = 1.0
        startprob = np.eye(S)[0]
    else:
        transmat = np.full((S, S), 0.1 / (S - 1))
        np.fill_diagonal(transmat, 0.9)
        startprob = np.full(S, 1.0 / S)
    b = np.stack([[1.0 * i, 0.5 * (i % 2)] for i in range(S)])
    W = rng.normal(scale=0.3, size=(S, D, P))  # noqa: N806
    covars = np.stack([np.array([[0.02, 0.005], [0.005, 0.03]])] * S)
    return PHMM(startprob, transmat, W, b, covars, topology)


def _sample_set(model: PHMM, n: int, rng: np.random.Generator):
    thetas = rng.normal(size=(n, P))
    seqs = [sample_phmm(model, th, int(rng.integers(40, 80)), rng)[0] for th in thetas]
    return seqs, thetas


@pytest.fixture(scope="module")
def trained():
    rng = np.random.default_rng(1)
    true = _true_model(rng)
    seqs, thetas = _sample_set(true, 40, rng)
    fit = train_phmm(seqs, thetas, S, n_iter=60, tol=1e-9)
    return true, seqs, thetas, fit


@pytest.mark.parametrize("topology", ["left-right", "ergodic"])
@pytest.mark.parametrize("reg", [(0.0, 0.0), (1e-2, 1e-1)])
def test_em_never_lowers_the_objective(topology: str, reg: tuple[float, float]) -> None:
    rng = np.random.default_rng(2)
    seqs, thetas = _sample_set(_true_model(rng, topology), 12, rng)
    fit = train_phmm(seqs, thetas, S, topology, n_iter=25, tol=0.0, covar_reg=reg[0],
                     w_ridge=reg[1])
    gains = np.diff(fit.objective)
    assert gains.min() >= -1e-9 * np.abs(fit.objective).max()
    if reg == (0.0, 0.0):  # without penalty J is the plain log-likelihood
        np.testing.assert_allclose(fit.objective, fit.log_likelihood)


@pytest.mark.parametrize("topology", ["left-right", "ergodic"])
def test_w_zero_equals_hmmlearn_gaussian_hmm(topology: str) -> None:
    rng = np.random.default_rng(3)
    true = _true_model(rng, topology)
    gaussian = PHMM(true.startprob, true.transmat, np.zeros_like(true.W), true.b, true.covars,
                    topology)
    reference = GaussianHMM(S, covariance_type="full")
    reference.startprob_ = true.startprob
    reference.transmat_ = true.transmat
    reference.means_ = true.b
    reference.covars_ = true.covars
    for length in (1, 7, 150):
        x, _ = sample_phmm(true, rng.normal(size=P), length, rng)
        ours = gaussian.log_likelihood(x, rng.normal(size=P))  # theta is irrelevant when W = 0
        assert abs(ours - reference.score(x)) < 1e-6


def test_forward_equals_enumeration_over_state_paths() -> None:
    rng = np.random.default_rng(4)
    n, t = 3, 5
    startprob = rng.dirichlet(np.ones(n))
    transmat = rng.dirichlet(np.ones(n), size=n)
    log_emis = rng.normal(size=(t, n))
    total = 0.0
    for path in np.ndindex(*(n,) * t):
        steps = zip(path[:-1], path[1:], strict=True)
        p = startprob[path[0]] * np.prod([transmat[a, c] for a, c in steps])
        total += p * np.exp(sum(log_emis[k, s] for k, s in enumerate(path)))
    assert forward_log(startprob, transmat, log_emis)[1] == pytest.approx(np.log(total), rel=1e-12)


def test_training_recovers_w_and_b_within_their_standard_errors(trained) -> None:
    """Given the states, [W_i b_i] is a least-squares fit with covariance Sigma_i (x) (Z^T Z)^-1.

    Z^T Z = sum_t gamma_ti z z^T is in the fit's statistics; with states this well separated
    the posteriors are near 0/1, so 5 standard errors bound every entry (P(|z| > 5) ~ 6e-7).
    """
    true, seqs, thetas, fit = trained
    stats = e_step(fit.model, seqs, thetas)
    model = fit.model
    for i in range(S):
        cov_z = np.linalg.inv(stats.zz[i])  # (P+1, P+1)
        se = np.sqrt(np.outer(np.diag(true.covars[i]), np.diag(cov_z)))  # (D, P+1)
        err = np.concatenate([model.W[i] - true.W[i], (model.b[i] - true.b[i])[:, None]], axis=1)
        assert np.all(np.abs(err) < 5 * se), (i, err / se)


def test_recognition_recovers_theta_within_the_information_bound(trained) -> None:
    """The EM estimate of theta is asymptotically N(theta, I^-1), I = sum gamma W^T Sigma^-1 W.

    With near-certain state posteriors I is the Fisher information, so each component of
    (theta_hat - theta) / sqrt(diag I^-1) is close to standard normal; 20 sequences x 2
    components all stay within 4.5 (P(|z| > 4.5) ~ 7e-6 each), for the *trained* model.
    """
    true, _, thetas, fit = trained
    rng = np.random.default_rng(5)
    for _ in range(20):
        theta = rng.normal(size=P)
        x, _ = sample_phmm(true, theta, 60, rng)
        est = estimate_theta(fit.model, x, starts=thetas)
        z = (est.theta - theta) / np.sqrt(np.diag(np.linalg.inv(est.information)))
        assert np.all(np.abs(z) < 4.5), z


def test_left_right_zeros_stay_zero(trained) -> None:
    _, _, _, fit = trained
    allowed = np.eye(S, dtype=bool) | np.eye(S, k=1, dtype=bool)
    assert np.all(fit.model.transmat[~allowed] == 0.0)
    assert np.all(fit.model.startprob[1:] == 0.0)
    np.testing.assert_allclose(fit.model.transmat.sum(axis=1), 1.0)


def test_dict_round_trip_through_json(trained) -> None:
    _, seqs, thetas, fit = trained
    back = PHMM.from_dict(json.loads(json.dumps(fit.model.to_dict())))
    assert back.log_likelihood(seqs[0], thetas[0]) == fit.model.log_likelihood(seqs[0], thetas[0])


def test_bad_input_raises() -> None:
    rng = np.random.default_rng(6)
    seqs, thetas = _sample_set(_true_model(rng), 3, rng)
    with pytest.raises(InvalidParameter, match="topology"):
        train_phmm(seqs, thetas, S, topology="bakis")
    with pytest.raises(ShapeMismatch, match="thetas"):
        train_phmm(seqs, thetas[:2], S)
    with pytest.raises(InvalidData, match="empty"):
        train_phmm([], np.zeros((0, P)), S)
    with pytest.raises(InvalidData, match="T_n >= 90"):
        train_phmm(seqs, thetas, 90)
