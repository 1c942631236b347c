"""Probabilistic semantic models (PSM), thesis 2.1.2, Eq. (6)-(16), and their evaluation (4.1.2).

A PSM lambda = {N_s, B}, Eq. (14), holds per phase bin i the probability of observing at least
one semantic event, B[2, i] = P(O_i = 1) = N_i / N_ex, Eq. (11), and B[1, i] = 1 - B[2, i],
Eq. (12)-(13), both clamped to [eps, 1 - eps] (end of 2.1.2.2) so that no bin has probability 0.
We store the counts N_i and N_ex and derive B, so a model round-trips exactly through JSON.

The cross-task comparison of 4.1.2 averages the log-likelihood (15) of a recording over every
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
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.semantic.events import (
    check_n_states,
    min_sequence_length,
    observations,
    uniform_state_index,
)

__all__ = [
    "DEFAULT_EPS",
    "PSM",
    "Classification",
    "SemanticModel",
    "CrossTaskResult",
    "check_eps",
    "classify",
    "cross_task_likelihoods",
    "expected_log_likelihood",
    "expected_log_likelihood_enumerated",
    "leave_one_out_log_likelihood",
    "log_likelihood",
    "log_likelihood_observations",
    "sample_events",
    "train_psm",
    "train_psm_from_observations",
    "unknown_threshold",
]

DEFAULT_EPS = 0.01
"""Default clamp for B. The thesis sets "some threshold eps" without a value; 0.01 is ours."""

_SCHEMA = "psm/1"


def check_eps(eps: float) -> float:
    """Return ``eps`` as a float after checking 0 < eps < 0.5.

    Raises:
        InvalidParameter: if eps is not a finite number strictly between 0 and 0.5.
    """
    if isinstance(eps, bool) or not isinstance(eps, int | float | np.floating | np.integer):
        raise InvalidParameter(f"eps must be a number in (0, 0.5), got {eps!r}")
    if not (0.0 < float(eps) < 0.5):
        raise InvalidParameter(f"eps must be in the open interval (0, 0.5), got {eps!r}")
    return float(eps)


def _check_observation_matrix(obs: ArrayLike, name: str) -> NDArray[np.uint8]:
    o = np.asarray(obs)
    if o.ndim != 2:
        raise ShapeMismatch(f"{name} must have shape (N, N_s), got {o.shape}")
    if np.any((o != 0) & (o != 1)):
        raise InvalidData(f"{name} must hold only 0 and 1")
    return o.astype(np.uint8)


@dataclass(frozen=True)
class PSM:
    """A probabilistic semantic model lambda = {N_s, B}, Eq. (14).

    Attributes:
        counts: (N_s,) N_i, the number of training sequences with an event in bin i, Eq. (10).
        n_examples: N_ex >= 1, the number of training sequences.
        eps: the clamp, 0 < eps < 0.5.
    """

    counts: NDArray[np.int64]
    n_examples: int
    eps: float = DEFAULT_EPS

    def __post_init__(self) -> None:
        """Check counts, N_ex and eps."""
        c = np.asarray(self.counts)
        if c.ndim != 1 or c.shape[0] < 1:
            raise ShapeMismatch(f"counts must have shape (N_s,) with N_s >= 1, got {c.shape}")
        if c.dtype.kind not in "iu" and not np.all(c == np.round(c)):
            raise InvalidData("counts must be integers")
        if isinstance(self.n_examples, bool) or int(self.n_examples) < 1:
            raise InvalidData(f"n_examples must be >= 1, got {self.n_examples!r}")
        c = c.astype(np.int64)
        if np.any(c < 0) or np.any(c > self.n_examples):
            raise InvalidData(f"counts must lie in [0, n_examples={self.n_examples}]")
        object.__setattr__(self, "counts", c)
        object.__setattr__(self, "n_examples", int(self.n_examples))
        object.__setattr__(self, "eps", check_eps(self.eps))

    @property
    def n_states(self) -> int:
        """N_s, the number of phase bins."""
        return int(self.counts.shape[0])

    @property
    def p_event(self) -> NDArray[np.float64]:
        """(N_s,) B[2, i] = clamp(N_i / N_ex, eps, 1 - eps), Eq. (11)."""
        return np.clip(self.counts / self.n_examples, self.eps, 1.0 - self.eps)

    @property
    def B(self) -> NDArray[np.float64]:  # noqa: N802 - the thesis's name
        """(2, N_s) observation matrix: row 0 P(O_i = 0), row 1 P(O_i = 1), Eq. (13)."""
        p = self.p_event
        return np.stack([1.0 - p, p])

    def log_likelihood(self, events: ArrayLike, phase: ArrayLike | None = None) -> float:
        """L* of one event sequence, Eq. (15)-(16); see :func:`log_likelihood`."""
        return log_likelihood(self, events, phase)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe description (ints, floats, lists) that :meth:`from_dict` reads back."""
        return {
            "schema": _SCHEMA,
            "n_states": self.n_states,
            "n_examples": self.n_examples,
            "eps": self.eps,
            "counts": [int(c) for c in self.counts],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PSM:
        """Rebuild a PSM from :meth:`to_dict` output.

        Raises:
            InvalidData: on a wrong schema, missing or unknown keys, or inconsistent values.
        """
        keys = {"schema", "n_states", "n_examples", "eps", "counts"}
        if not isinstance(data, Mapping) or set(data) != keys:
            got = sorted(data) if isinstance(data, Mapping) else type(data).__name__
            raise InvalidData(f"a PSM dict needs exactly the keys {sorted(keys)}, got {got}")
        if data["schema"] != _SCHEMA:
            raise InvalidData(f"PSM schema must be {_SCHEMA!r}, got {data['schema']!r}")
        if len(data["counts"]) != data["n_states"]:
            raise InvalidData(
                f"counts has {len(data['counts'])} entries but n_states is {data['n_states']}"
            )
        return cls(np.asarray(data["counts"], dtype=np.int64), data["n_examples"], data["eps"])


def train_psm_from_observations(obs: ArrayLike, eps: float = DEFAULT_EPS) -> PSM:
    """Train a PSM from per-bin observations, Eq. (10)-(13).

    Args:
        obs: (N_ex, N_s) O_in in {0, 1}, one row per training sequence.
        eps: clamp of B, 0 < eps < 0.5.

    Raises:
        InvalidData: if the training set is empty or obs is not 0/1.
    """
    o = _check_observation_matrix(obs, "obs")
    if o.shape[0] == 0:
        raise InvalidData("the training set is empty: at least one sequence is needed")
    return PSM(o.sum(axis=0, dtype=np.int64), o.shape[0], eps)


def train_psm(
    sequences: Sequence[ArrayLike],
    n_states: int,
    eps: float = DEFAULT_EPS,
    phases: Sequence[ArrayLike] | None = None,
) -> PSM:
    """Train a PSM from N_ex event sequences, Eq. (6)-(14).

    Args:
        sequences: N_ex >= 1 event sequences, each (T_n,) in {0, 1}, T_n >= max(2, N_s).
        n_states: N_s >= 1.
        eps: clamp of B, 0 < eps < 0.5.
        phases: optional phase per sequence, (T_n,) each; uniform time scaling by default.

    Raises:
        InvalidData: on an empty training set or a bad sequence; InvalidParameter on N_s or eps.
    """
    check_n_states(n_states)
    check_eps(eps)
    if len(sequences) == 0:
        raise InvalidData("the training set is empty: at least one sequence is needed")
    if phases is not None and len(phases) != len(sequences):
        raise ShapeMismatch(f"{len(phases)} phases given for {len(sequences)} sequences")
    obs = [
        observations(s, n_states, None if phases is None else phases[n])
        for n, s in enumerate(sequences)
    ]
    return train_psm_from_observations(np.stack(obs), eps)


def log_likelihood_observations(psm: PSM, obs: ArrayLike) -> NDArray[np.float64] | float:
    """L* = sum_i log B[O_i + 1, i] for one or many observation vectors, Eq. (15)-(16).

    Args:
        psm: the model.
        obs: (N_s,) or (N, N_s) observations in {0, 1}.

    Returns:
        A float for (N_s,) input, else (N,) log-likelihoods [nats].
    """
    o = np.asarray(obs)
    if o.shape[-1:] != (psm.n_states,) or o.ndim > 2:
        raise ShapeMismatch(f"obs must have shape (..., {psm.n_states}), got {o.shape}")
    if np.any((o != 0) & (o != 1)):
        raise InvalidData("obs must hold only 0 and 1")
    log_p1 = np.log(psm.p_event)
    log_p0 = np.log1p(-psm.p_event)
    out = o @ (log_p1 - log_p0) + log_p0.sum()
    return float(out) if o.ndim == 1 else np.asarray(out, dtype=np.float64)


def log_likelihood(psm: PSM, events: ArrayLike, phase: ArrayLike | None = None) -> float:
    """Log-likelihood L* of an event sequence under a PSM, Eq. (15)-(16).

    Args:
        psm: the model.
        events: (T,) event sequence in {0, 1}, T >= max(2, N_s).
        phase: optional (T,) phase; uniform time scaling, Eq. (3), by default.

    Returns:
        L* [nats].
    """
    return float(log_likelihood_observations(psm, observations(events, psm.n_states, phase)))


def unknown_threshold(
    psm: PSM, held_out: Sequence[ArrayLike], phases: Sequence[ArrayLike] | None = None
) -> float:
    """The "unknown" threshold: the lowest L* over held-out examples of the model (2.1.2.2).

    Args:
        psm: the model.
        held_out: examples of the model's action not used in training (at least one).
        phases: optional phase per example.

    Raises:
        InvalidData: if ``held_out`` is empty.
    """
    if len(held_out) == 0:
        raise InvalidData("the held-out set is empty: at least one example is needed")
    scores = [
        log_likelihood(psm, s, None if phases is None else phases[n])
        for n, s in enumerate(held_out)
    ]
    return float(min(scores))


class SemanticModel(Protocol):
    """What :func:`classify` needs of a model: a log-likelihood of an event sequence."""

    def log_likelihood(self, events: ArrayLike, phase: ArrayLike | None = None) -> float:
        """Log-likelihood [nats] of a (T,) event sequence with an optional (T,) phase."""
        ...


@dataclass(frozen=True)
class Classification:
    """The outcome of :func:`classify`.

    Attributes:
        label: the winning model's name, or None for "unknown".
        log_likelihoods: L* under every model, by name.
    """

    label: str | None
    log_likelihoods: dict[str, float]


def classify(
    models: Mapping[str, SemanticModel],
    events: ArrayLike,
    thresholds: Mapping[str, float] | None = None,
    phase: ArrayLike | None = None,
) -> Classification:
    """Classify an event sequence by the highest L* over several models (2.1.2.2).

    Models are PSMs, Eq. (15), or anything with the same ``log_likelihood`` (the KDE PSM).

    With ``thresholds``, models whose L* falls below their own threshold drop out; the label is
    the best of the rest, and None ("unknown") when every model drops out.

    Args:
        models: at least one named model (PSMs' N_s may differ).
        events: (T,) event sequence, T >= max(2, N_s) for every model.
        thresholds: optional per-model threshold (see :func:`unknown_threshold`); keys must be
            exactly the model names.
        phase: optional (T,) phase.

    Raises:
        InvalidParameter: if there are no models or the threshold keys differ from the names.
    """
    if len(models) == 0:
        raise InvalidParameter("classify needs at least one model")
    if thresholds is not None and set(thresholds) != set(models):
        raise InvalidParameter(
            f"thresholds must name exactly the models {sorted(models)}, got {sorted(thresholds)}"
        )
    scores = {name: float(m.log_likelihood(events, phase)) for name, m in models.items()}
    passing = {
        n: s for n, s in scores.items() if thresholds is None or s >= thresholds[n]
    }
    label = max(passing, key=passing.__getitem__) if passing else None
    return Classification(label, scores)


def sample_events(psm: PSM, n_samples: int, rng: np.random.Generator) -> NDArray[np.uint8]:
    """Draw an event sequence from a PSM under uniform phase (a generator for tests and demos).

    Each bin independently fires with probability B[2, i]; a firing bin gets one event at a
    uniformly chosen sample inside it. So ``observations(sample) ~ Bernoulli(B[2, :])``.

    Args:
        psm: the model.
        n_samples: T >= max(2, N_s).
        rng: the random generator.

    Returns:
        (T,) uint8 events.
    """
    if n_samples < min_sequence_length(psm.n_states):
        raise InvalidData(
            f"n_samples={n_samples} is below the minimum {min_sequence_length(psm.n_states)}"
        )
    idx = uniform_state_index(n_samples, psm.n_states)
    fire = rng.random(psm.n_states) < psm.p_event
    events = np.zeros(n_samples, dtype=np.uint8)
    for i in np.flatnonzero(fire):
        members = np.flatnonzero(idx == i)
        events[members[rng.integers(members.shape[0])]] = 1
    return events


def _check_pool(pool: ArrayLike, k: int) -> NDArray[np.uint8]:
    p = _check_observation_matrix(pool, "pool")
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
    t = _check_observation_matrix(test, "test")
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
    t = _check_observation_matrix(test, "test")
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
    o = _check_observation_matrix(obs, "obs")
    if o.shape[0] < 2:
        raise InvalidData(f"leave-one-out needs at least 2 examples, got {o.shape[0]}")
    _check_pool(o[1:], k)
    a1, a0 = _hypergeometric_log_tables(o.shape[0] - 1, int(k), check_eps(eps))
    counts = o.sum(axis=0, dtype=np.int64)[None, :] - o  # pool counts without r, (n, N_s)
    return np.sum(np.where(o == 1, a1[counts], a0[counts]), axis=1)
