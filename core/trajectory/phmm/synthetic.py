"""Random known PHMMs and training sets drawn from them: the check that training recovers W.

:func:`random_phmm` draws a left-right PHMM like a reaching movement: state means b_i on a
random walk (steps of ``step`` [m] per dimension), W_i with entries N(0, ``w_scale``), random
rotated covariances with standard deviations in [5, 20] mm, expected state durations d_i in
[10, 40] samples (A_ii = 1 - 1 / d_i). :func:`training_set` draws N sequences with theta uniform
in [-0.2, 0.2]^P and lengths uniform in [0.6, 1.1] S mean(d_i) (the mean over the states that
are left, the last one being absorbing), so some sequences stop before the last states (they do
not all cover every state). :func:`w_correlation` compares a learned W
with the true one (states matched by index: a left-right model has one order).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.trajectory.phmm.model import PHMM, sample_phmm

__all__ = ["random_phmm", "training_set", "w_correlation"]


def random_phmm(
    rng: np.random.Generator,
    n_states: int = 8,
    n_dims: int = 3,
    n_params: int = 2,
    step: float = 0.08,
    w_scale: float = 0.5,
) -> PHMM:
    """A random left-right PHMM (module docstring)."""
    b = np.cumsum(rng.normal(scale=step, size=(n_states, n_dims)), axis=0)
    W = rng.normal(scale=w_scale, size=(n_states, n_dims, n_params))  # noqa: N806
    covars = []
    for _ in range(n_states):
        q, _ = np.linalg.qr(rng.normal(size=(n_dims, n_dims)))
        sd = rng.uniform(0.005, 0.02, size=n_dims)
        covars.append(q @ np.diag(sd**2) @ q.T)
    duration = rng.uniform(10.0, 40.0, size=n_states)
    transmat = np.diag(1.0 - 1.0 / duration) + np.diag(1.0 / duration[:-1], 1)
    transmat[-1] = 0.0
    transmat[-1, -1] = 1.0
    return PHMM(np.eye(n_states)[0], transmat, W, b, np.stack(covars))


def training_set(
    model: PHMM, rng: np.random.Generator, n_sequences: int = 20
) -> tuple[list[NDArray[np.float64]], NDArray[np.float64]]:
    """N sequences (T_n, D) and their thetas (N, P) (module docstring)."""
    stays = 1.0 / (1.0 - np.diag(model.transmat)[:-1])  # expected durations of states < S - 1
    total = float(stays.mean()) * model.n_states  # the absorbing last state: the mean duration
    thetas = rng.uniform(-0.2, 0.2, size=(n_sequences, model.n_params))
    lengths = (rng.uniform(0.6, 1.1, size=n_sequences) * total).astype(int)
    lengths = np.maximum(lengths, model.n_states)
    seqs = [sample_phmm(model, th, int(n), rng)[0] for th, n in zip(thetas, lengths, strict=True)]
    return seqs, thetas


def w_correlation(learned: PHMM, true: PHMM) -> float:
    """Pearson correlation of the entries of the learned and the true W (same shape)."""
    return float(np.corrcoef(learned.W.ravel(), true.W.ravel())[0, 1])
