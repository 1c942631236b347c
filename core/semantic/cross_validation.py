"""The cross-task comparison of 4.1.2 (Fig. 16), exactly, without enumeration.

It averages the log-likelihood (15) of a recording over every
training set of size k drawn from a pool of m examples. Each bin's count in a uniformly random
k-subset is hypergeometric, X_i ~ Hyp(m, c_i, k), and (15) is a sum over bins, so by linearity

    E[L*] = sum_i E[log clamp(X_i / k)]          if O*_i = 1,
            sum_i E[log (1 - clamp(X_i / k))]    if O*_i = 0,

exactly, with the clamp applied per training set as in the enumeration: no enumeration needed.
"""

from __future__ import annotations

import functools
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.semantic.events import check_n_states, observations
from core.semantic.psm import (
    DEFAULT_EPS,
    check_eps,
    check_observation_matrix,
    log_likelihood_observations,
    train_psm_from_observations,
)

__all__ = [
    "CrossTaskResult",
    "cross_task_likelihoods",
    "expected_log_likelihood",
    "expected_log_likelihood_enumerated",
    "leave_one_out_log_likelihood",
]


def _check_pool(pool: ArrayLike, k: int) -> NDArray[np.uint8]:
    p = check_observation_matrix(pool, "pool")
    if isinstance(k, bool) or not isinstance(k, int | np.integer) or not 1 <= k <= p.shape[0]:
        raise InvalidParameter(f"k must be an integer in [1, {p.shape[0]}] (pool size), got {k!r}")
    return p


@functools.lru_cache(maxsize=256)
def _hypergeometric_log_tables(
    m: int, k: int, eps: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """E[log clamp(X/k)] and E[log(1 - clamp(X/k))] for X ~ Hyp(m, c, k), for c = 0..m.

    The pmf C(c, x) C(m - c, k - x) / C(m, k) is formed from exact integers. Cached (the
    tables depend on m, k, eps only) and returned read-only.

    Returns:
        Two (m + 1,) tables indexed by the pool count c.
    """
    x = np.arange(k + 1)
    p = np.clip(x / k, eps, 1.0 - eps)
    log_p1, log_p0 = np.log(p), np.log1p(-p)
    total = math.comb(m, k)
    pmf = np.array(
        [[math.comb(c, j) * math.comb(m - c, k - j) / total for j in x] for c in range(m + 1)]
    )
    a1, a0 = pmf @ log_p1, pmf @ log_p0
    a1.flags.writeable = False
    a0.flags.writeable = False
    return a1, a0


def expected_log_likelihood(
    pool: ArrayLike, k: int, test: ArrayLike, eps: float = DEFAULT_EPS
) -> NDArray[np.float64]:
    """Mean L* over every PSM trained on a k-subset of a pool, in closed form (4.1.2).

    Exact: the average over all C(m, k) training sets of Eq. (15), with the clamp applied per
    training set, equals sum_i E[log B_i(O*_i)] with the bin count hypergeometric (module doc).

    Args:
        pool: (m, N_s) observations of the m candidate training examples.
        k: training set size, 1 <= k <= m.
        test: (R, N_s) observations of the sequences to score.
        eps: clamp of B.

    Returns:
        (R,) expected log-likelihoods [nats].
    """
    p = _check_pool(pool, k)
    t = check_observation_matrix(test, "test")
    if t.shape[1] != p.shape[1]:
        raise ShapeMismatch(f"test has {t.shape[1]} bins but pool has {p.shape[1]}")
    a1, a0 = _hypergeometric_log_tables(p.shape[0], int(k), check_eps(eps))
    counts = p.sum(axis=0)
    e1, e0 = a1[counts], a0[counts]
    return t @ (e1 - e0) + e0.sum()


def expected_log_likelihood_enumerated(
    pool: ArrayLike, k: int, test: ArrayLike, eps: float = DEFAULT_EPS
) -> NDArray[np.float64]:
    """The slow reference for :func:`expected_log_likelihood`: train all C(m, k) PSMs.

    As in the thesis (4.1.2): every k-subset of the pool trains a PSM, Eq. (10)-(13), every PSM
    scores the test sequences, Eq. (15), and the scores are averaged.
    """
    p = _check_pool(pool, k)
    t = check_observation_matrix(test, "test")
    total = np.zeros(t.shape[0])
    n = 0
    for subset in itertools.combinations(range(p.shape[0]), int(k)):
        total += log_likelihood_observations(train_psm_from_observations(p[list(subset)], eps), t)
        n += 1
    return total / n


@dataclass(frozen=True)
class CrossTaskResult:
    """The likelihood matrix of Fig. 16.

    Attributes:
        matrix: (R, A) mean L* of recording r under action model a [nats].
        actions: (A,) model names, in column order.
        row_actions: (R,) the action each recording belongs to.
        train_sizes: k used for each model, by name.
    """

    matrix: NDArray[np.float64]
    actions: tuple[str, ...]
    row_actions: tuple[str, ...]
    train_sizes: dict[str, int]


def cross_task_likelihoods(
    examples: Mapping[str, Sequence[ArrayLike]],
    n_states: int,
    eps: float = DEFAULT_EPS,
    train_fraction: float = 0.75,
) -> CrossTaskResult:
    """Cross-task comparison of 4.1.2 / Fig. 16, exactly, without enumeration.

    For action a with n_a examples, k_a = round(train_fraction (n_a - 1)) (15 for n_a = 21).
    Each recording r is scored under model a averaged over every k_a-subset of a's examples
    other than r (all of them when r belongs to another action); see
    :func:`expected_log_likelihood`.

    Args:
        examples: per action, its event sequences (each (T,), uniform phase).
        n_states: N_s, shared by all models.
        eps: clamp of B.
        train_fraction: share of the other examples in each training set, in (0, 1].

    Raises:
        InvalidParameter: if an action has fewer than 2 examples or k_a would be 0.
    """
    check_n_states(n_states)
    if not 0.0 < train_fraction <= 1.0:
        raise InvalidParameter(f"train_fraction must be in (0, 1], got {train_fraction!r}")
    actions = tuple(examples)
    obs = {a: np.stack([observations(s, n_states) for s in examples[a]]) for a in actions}
    rows = np.concatenate([obs[a] for a in actions])
    row_actions = tuple(a for a in actions for _ in range(obs[a].shape[0]))
    sizes = {a: round(train_fraction * (obs[a].shape[0] - 1)) for a in actions}
    for a in actions:
        if sizes[a] < 1:
            raise InvalidParameter(
                f"action {a!r} has {obs[a].shape[0]} examples: too few for train_fraction "
                f"{train_fraction} (need k >= 1 from the n - 1 others)"
            )
    matrix = np.column_stack([_model_column(obs[a], sizes[a], eps, rows, row_actions, a)
                              for a in actions])
    return CrossTaskResult(matrix, actions, row_actions, sizes)


def _model_column(
    own: NDArray[np.uint8],
    k: int,
    eps: float,
    rows: NDArray[np.uint8],
    row_actions: tuple[str, ...],
    action: str,
) -> NDArray[np.float64]:
    """One column of Fig. 16: every recording under the model of ``action``."""
    out = expected_log_likelihood(own, k, rows, eps)
    out[np.flatnonzero(np.array(row_actions) == action)] = leave_one_out_log_likelihood(
        own, k, eps
    )
    return out


def leave_one_out_log_likelihood(
    obs: ArrayLike, k: int, eps: float = DEFAULT_EPS
) -> NDArray[np.float64]:
    """Each example's mean L* over every k-subset of the other n - 1 examples (4.1.2), exactly.

    The diagonal blocks of Fig. 16: example r is scored by every PSM trained on k of the
    others; the pool counts are the column sums minus r's own row (module docstring).

    Args:
        obs: (n, N_s) observations of one action's n >= 2 examples.
        k: training set size, 1 <= k <= n - 1.
        eps: clamp of B.

    Returns:
        (n,) expected log-likelihoods [nats].
    """
    o = check_observation_matrix(obs, "obs")
    if o.shape[0] < 2:
        raise InvalidData(f"leave-one-out needs at least 2 examples, got {o.shape[0]}")
    _check_pool(o[1:], k)
    a1, a0 = _hypergeometric_log_tables(o.shape[0] - 1, int(k), check_eps(eps))
    counts = o.sum(axis=0, dtype=np.int64)[None, :] - o  # pool counts without r, (n, N_s)
    return np.sum(np.where(o == 1, a1[counts], a0[counts]), axis=1)
