"""Probabilistic semantic models (PSM), thesis 2.1.2, Eq. (6)-(16), and their evaluation (4.1.2).

A PSM lambda = {N_s, B}, Eq. (14), holds per phase bin i the probability of observing at least
one semantic event, B[2, i] = P(O_i = 1) = N_i / N_ex, Eq. (11), and B[1, i] = 1 - B[2, i],
Eq. (12)-(13), both clamped to [eps, 1 - eps] (end of 2.1.2.2) so that no bin has probability 0.
We store the counts N_i and N_ex and derive B, so a model round-trips exactly through JSON.

A PSM carries its phase mapping (:data:`core.semantic.events.PHASES`): ``"uniform"``, Eq. (3),
or ``"arc_length"``, the normalised arc length of the hand's path over the sequence (2.1.2.1.1,
2.2.1.2). Training and scoring use the same mapping: an arc-length PSM scores a sequence only
with its hand path and refuses one without (no fallback to uniform). A stored PSM without the
``phase`` key (written before the key existed) reads back as uniform, which it was.

Classification by the highest L* is in :mod:`core.semantic.classification`, the exact
cross-validation of 4.1.2 in :mod:`core.semantic.cross_validation`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.semantic.events import (
    PHASES,
    check_n_states,
    min_sequence_length,
    observations,
    sequence_phase,
    uniform_state_index,
)

__all__ = [
    "DEFAULT_EPS",
    "DEFAULT_STATES",
    "PSM",
    "STATES_RULE",
    "check_eps",
    "check_observation_matrix",
    "default_n_states",
    "log_likelihood",
    "log_likelihood_observations",
    "sample_events",
    "train_psm",
    "train_psm_from_observations",
]

DEFAULT_EPS = 0.01
"""Default clamp for B. The thesis sets "some threshold eps" without a value; 0.01 is ours."""

DEFAULT_STATES = {"uniform": 10, "arc_length": 25}
"""Default N_s per phase mapping: 25 bins for the arc-length phase, 10 for the uniform one (the
figures tuned on the kitchen data, docs/experiments/psm.md)."""

STATES_RULE = ("n_states unset: 10 under uniform phase; 25 under arc-length phase, lowered to "
               "the shortest training segment's frames but not below 10")
"""The stated default of a PSM's N_s (:func:`default_n_states`)."""

_SCHEMA = "psm/1"


def default_n_states(phase: str, shortest: int) -> int:
    """N_s by :data:`STATES_RULE` for segments of at least ``shortest`` samples.

    A uniform PSM gets :data:`DEFAULT_STATES` ``["uniform"]``; an arc-length one
    ``["arc_length"]``, lowered to ``shortest`` (a PSM needs T >= N_s samples to phase a
    sequence) but not below the uniform default.

    Raises:
        InvalidParameter: a phase not in :data:`core.semantic.events.PHASES`.
    """
    if phase not in PHASES:
        raise InvalidParameter(f"phase={phase!r} is unknown; allowed: {PHASES}")
    if phase == "uniform":
        return DEFAULT_STATES["uniform"]
    return min(DEFAULT_STATES["arc_length"], max(DEFAULT_STATES["uniform"], int(shortest)))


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


def check_observation_matrix(obs: ArrayLike, name: str) -> NDArray[np.uint8]:
    """Observations (N, N_s) of 0 and 1 as uint8; ``name`` names the argument in errors.

    Raises:
        ShapeMismatch: unless 2-D; InvalidData: on a value other than 0 and 1.
    """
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
        phase: the phase mapping it was trained with and scores with, one of
            :data:`core.semantic.events.PHASES`.
    """

    counts: NDArray[np.int64]
    n_examples: int
    eps: float = DEFAULT_EPS
    phase: str = "uniform"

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
        if self.phase not in PHASES:
            raise InvalidParameter(f"phase must be one of {list(PHASES)}, got {self.phase!r}")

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

    def log_likelihood(self, events: ArrayLike, phase: ArrayLike | None = None,
                       path: ArrayLike | None = None) -> float:
        """L* of one event sequence, Eq. (15)-(16); see :func:`log_likelihood`."""
        return log_likelihood(self, events, phase, path)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe description (ints, floats, lists) that :meth:`from_dict` reads back."""
        return {
            "schema": _SCHEMA,
            "n_states": self.n_states,
            "n_examples": self.n_examples,
            "eps": self.eps,
            "counts": [int(c) for c in self.counts],
            "phase": self.phase,
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PSM:
        """Rebuild a PSM from :meth:`to_dict` output.

        Raises:
            InvalidData: on a wrong schema, missing or unknown keys, or inconsistent values.
        """
        keys = {"schema", "n_states", "n_examples", "eps", "counts"}
        if not isinstance(data, Mapping) or not keys <= set(data) <= keys | {"phase"}:
            got = sorted(data) if isinstance(data, Mapping) else type(data).__name__
            raise InvalidData(f"a PSM dict needs the keys {sorted(keys)} and optionally "
                              f"'phase', got {got}")
        if data["schema"] != _SCHEMA:
            raise InvalidData(f"PSM schema must be {_SCHEMA!r}, got {data['schema']!r}")
        if len(data["counts"]) != data["n_states"]:
            raise InvalidData(
                f"counts has {len(data['counts'])} entries but n_states is {data['n_states']}"
            )
        return cls(np.asarray(data["counts"], dtype=np.int64), data["n_examples"], data["eps"],
                   data.get("phase", "uniform"))


def train_psm_from_observations(obs: ArrayLike, eps: float = DEFAULT_EPS,
                                phase: str = "uniform") -> PSM:
    """Train a PSM from per-bin observations, Eq. (10)-(13).

    Args:
        obs: (N_ex, N_s) O_in in {0, 1}, one row per training sequence.
        eps: clamp of B, 0 < eps < 0.5.
        phase: the phase mapping the observations were binned with (stored in the model).

    Raises:
        InvalidData: if the training set is empty or obs is not 0/1.
    """
    o = check_observation_matrix(obs, "obs")
    if o.shape[0] == 0:
        raise InvalidData("the training set is empty: at least one sequence is needed")
    return PSM(o.sum(axis=0, dtype=np.int64), o.shape[0], eps, phase)


def train_psm(
    sequences: Sequence[ArrayLike],
    n_states: int,
    eps: float = DEFAULT_EPS,
    phases: Sequence[ArrayLike] | None = None,
    *,
    phase: str = "uniform",
    paths: Sequence[ArrayLike] | None = None,
) -> PSM:
    """Train a PSM from N_ex event sequences, Eq. (6)-(14).

    Args:
        sequences: N_ex >= 1 event sequences, each (T_n,) in {0, 1}, T_n >= max(2, N_s).
        n_states: N_s >= 1.
        eps: clamp of B, 0 < eps < 0.5.
        phases: optional explicit phase per sequence, (T_n,) each, for a uniform model (a
            caller's own phase; the model is labelled uniform).
        phase: the model's phase mapping (:data:`core.semantic.events.PHASES`); with
            ``"arc_length"`` each sequence is phased by its path's normalised arc length.
        paths: (T_n, D) hand path per sequence [m], needed by ``"arc_length"``.

    Raises:
        InvalidData: on an empty training set, a bad sequence, or ``"arc_length"`` without a
            path; InvalidParameter on N_s, eps or phase, or explicit phases with
            ``"arc_length"``.
    """
    check_n_states(n_states)
    check_eps(eps)
    if len(sequences) == 0:
        raise InvalidData("the training set is empty: at least one sequence is needed")
    if phases is not None and phase != "uniform":
        raise InvalidParameter(f"explicit phases are for a uniform model, not phase={phase!r}")
    for name, given in (("phases", phases), ("paths", paths)):
        if given is not None and len(given) != len(sequences):
            raise ShapeMismatch(f"{len(given)} {name} given for {len(sequences)} sequences")
    own: Sequence[ArrayLike | None] = phases if phases is not None else [
        sequence_phase(phase, np.shape(s)[0] if np.ndim(s) else 0,
                       None if paths is None else paths[n])
        for n, s in enumerate(sequences)]
    obs = [observations(s, n_states, own[n]) for n, s in enumerate(sequences)]
    return train_psm_from_observations(np.stack(obs), eps, phase)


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


def log_likelihood(psm: PSM, events: ArrayLike, phase: ArrayLike | None = None,
                   path: ArrayLike | None = None) -> float:
    """Log-likelihood L* of an event sequence under a PSM, Eq. (15)-(16).

    Args:
        psm: the model.
        events: (T,) event sequence in {0, 1}, T >= max(2, N_s).
        phase: optional explicit (T,) phase; by default the model's own mapping
            (:func:`core.semantic.events.sequence_phase`).
        path: (T, D) hand path [m] at the events' samples; an arc-length PSM needs it when no
            explicit phase is given, a uniform one does not read it.

    Returns:
        L* [nats].

    Raises:
        InvalidData: an arc-length PSM given neither a phase nor a path, or bad events.
    """
    if phase is None:
        phase = sequence_phase(psm.phase, np.shape(events)[0] if np.ndim(events) else 0, path)
    return float(log_likelihood_observations(psm, observations(events, psm.n_states, phase)))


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
