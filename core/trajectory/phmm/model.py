"""The parametric HMM lambda = {pi, A, W, b, Sigma}, Eq. (84): checks, posteriors, sampling.

Notation: the package docstring (:mod:`core.trajectory.phmm`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.numerics import safe_log
from core.trajectory.phmm.forward import (
    backward_log,
    forward_log,
    gaussian_factors,
    gaussian_log_emissions,
)
from core.trajectory.phmm.scaled import scaled_forward, scaled_posteriors

__all__ = [
    "PHMM",
    "TOPOLOGIES",
    "check_sequence",
    "check_sequences",
    "check_theta",
    "check_topology",
    "posteriors",
    "posteriors_log",
    "sample_phmm",
    "uniform_alignment",
]

TOPOLOGIES = ("left-right", "ergodic")


@dataclass(frozen=True)
class PHMM:
    """A parametric HMM, Eq. (84).

    Attributes:
        startprob: pi (S,).
        transmat: A (S, S), rows sum to 1.
        W: (S, D, P) [m / theta unit].
        b: (S, D) [m].
        covars: Sigma (S, D, D) [m^2], symmetric positive definite.
        topology: one of :data:`TOPOLOGIES`.
    """

    startprob: NDArray[np.float64]
    transmat: NDArray[np.float64]
    W: NDArray[np.float64]  # noqa: N815 - the thesis's name
    b: NDArray[np.float64]
    covars: NDArray[np.float64]
    topology: str = "left-right"

    def __post_init__(self) -> None:
        check_topology(self.topology)
        s, d = np.shape(self.b)
        if np.shape(self.startprob) != (s,) or np.shape(self.transmat) != (s, s):
            raise ShapeMismatch(
                f"startprob {np.shape(self.startprob)} and transmat {np.shape(self.transmat)} "
                f"must be ({s},) and ({s}, {s}) for b of shape ({s}, {d})"
            )
        if np.ndim(self.W) != 3 or np.shape(self.W)[:2] != (s, d):
            raise ShapeMismatch(f"W must have shape ({s}, {d}, P), got {np.shape(self.W)}")
        if np.shape(self.covars) != (s, d, d):
            raise ShapeMismatch(
                f"covars must have shape ({s}, {d}, {d}), got {np.shape(self.covars)}"
            )

    @property
    def n_states(self) -> int:
        """S."""
        return int(self.b.shape[0])

    @property
    def n_dims(self) -> int:
        """D."""
        return int(self.b.shape[1])

    @property
    def n_params(self) -> int:
        """P."""
        return int(self.W.shape[2])

    def means(self, theta: ArrayLike) -> NDArray[np.float64]:
        """mu_i(theta) = W_i theta + b_i, (S, D)."""
        return self.W @ check_theta(theta, self.n_params) + self.b

    def log_emissions(self, X: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:  # noqa: N803
        """Per-frame log N(x_t; mu_i(theta), Sigma_i), (T, S) (:func:`gaussian_log_emissions`)."""
        x = check_sequence(X, self.n_dims)
        return gaussian_log_emissions(x, self.means(theta), self.covars, self.factors)

    @cached_property
    def factors(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The covariances' inverse Cholesky factors and log-determinants (computed once).

        Raises:
            InvalidData: if a covariance is not positive definite.
        """
        return gaussian_factors(self.covars)

    def log_likelihood(self, X: ArrayLike, theta: ArrayLike,  # noqa: N803
                       final_state: bool = False) -> float:
        """The log-likelihood log p(X | theta, lambda) by the forward algorithm [nats].

        With ``final_state``, of the paths that end in the last state only. The scaled banded
        solves of :mod:`core.trajectory.phmm.scaled`; the log-space recursion where their
        error bound refuses the read-out.
        """
        log_emis = self.log_emissions(X, theta)
        out = scaled_forward(self.startprob, self.transmat, log_emis)
        fast = None if out is None else out.log_likelihood(final_state)
        if fast is not None:
            return fast
        log_alpha, ll = forward_log(self.startprob, self.transmat, log_emis)
        return float(log_alpha[-1, -1]) if final_state else ll

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe dict (nested lists of floats)."""
        return {
            "topology": self.topology,
            "startprob": self.startprob.tolist(),
            "transmat": self.transmat.tolist(),
            "W": self.W.tolist(),
            "b": self.b.tolist(),
            "covars": self.covars.tolist(),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> PHMM:
        """Inverse of :meth:`to_dict`.

        Raises:
            InvalidData: if a key is missing; ShapeMismatch: if the arrays disagree.
        """
        keys = ("topology", "startprob", "transmat", "W", "b", "covars")
        missing = [k for k in keys if k not in data]
        if missing:
            raise InvalidData(f"PHMM dict lacks {missing}; needs {list(keys)}")
        arrays = {k: np.asarray(data[k], dtype=np.float64) for k in keys[1:]}
        return cls(topology=str(data["topology"]), **arrays)


# ----------------------------------------------------------------------------- checks, posteriors


def check_topology(topology: str) -> None:
    """Raise InvalidParameter unless ``topology`` is one of :data:`TOPOLOGIES`."""
    if topology not in TOPOLOGIES:
        raise InvalidParameter(f"topology={topology!r} is unknown; allowed: {TOPOLOGIES}")


def check_sequence(X: ArrayLike, n_dims: int | None = None) -> NDArray[np.float64]:  # noqa: N803
    """One sequence (T, D) as floats, T >= 1, D = ``n_dims`` when given.

    Raises:
        ShapeMismatch: on another shape; InvalidData: on NaN or inf.
    """
    x = np.asarray(X, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] < 1 or (n_dims is not None and x.shape[1] != n_dims):
        want = f"(T, {n_dims})" if n_dims is not None else "(T, D)"
        raise ShapeMismatch(f"a sequence must have shape {want} with T >= 1, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InvalidData("a sequence holds NaN or inf")
    return x


def check_theta(theta: ArrayLike, n_params: int) -> NDArray[np.float64]:
    """A parameter theta (P,) as floats, P = ``n_params``.

    Raises:
        ShapeMismatch: on another shape; InvalidData: on NaN or inf.
    """
    th = np.asarray(theta, dtype=np.float64)
    if th.shape != (n_params,):
        raise ShapeMismatch(f"theta must have shape ({n_params},), got {th.shape}")
    if not np.all(np.isfinite(th)):
        raise InvalidData(f"theta holds NaN or inf: {th}")
    return th


def check_sequences(
    sequences: Sequence[ArrayLike], thetas: ArrayLike
) -> tuple[list[NDArray[np.float64]], NDArray[np.float64]]:
    """Check N training sequences (T_n, D) and their parameters (N, P).

    Raises:
        InvalidData: on an empty set or NaN; ShapeMismatch: on disagreeing shapes.
    """
    if len(sequences) == 0:
        raise InvalidData("the training set is empty: at least one sequence is needed")
    xs = [check_sequence(sequences[0])]
    xs += [check_sequence(s, xs[0].shape[1]) for s in sequences[1:]]
    th = np.asarray(thetas, dtype=np.float64)
    if th.ndim != 2 or th.shape[0] != len(xs):
        raise ShapeMismatch(f"thetas must have shape ({len(xs)}, P), got {th.shape}")
    if not np.all(np.isfinite(th)):
        raise InvalidData("thetas hold NaN or inf")
    return xs, th


def posteriors(
    model: PHMM, X: NDArray[np.float64], theta: NDArray[np.float64],  # noqa: N803
    final_state: bool = False,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """State posteriors gamma (T, S), expected transitions sum_t xi_t (S, S), log p(X | theta).

    With ``final_state``, of the paths that end in the last state only (the posteriors given
    that the sequence ends there, and the log-likelihood of those paths).

    Raises:
        InvalidData: no path has a nonzero probability (e.g. a left-right model asked to end
            in its last state after fewer samples than states).

    The scaled banded solves of :mod:`core.trajectory.phmm.scaled`; where their error bound
    refuses them, :func:`posteriors_log` (the log-space reference).
    """
    log_emis = model.log_emissions(X, theta)
    fast = scaled_posteriors(model.startprob, model.transmat, log_emis, final_state)
    if fast is not None:
        return fast.gamma, fast.xi, fast.log_likelihood
    return _posteriors_from(model, log_emis, final_state)


def posteriors_log(
    model: PHMM, X: NDArray[np.float64], theta: NDArray[np.float64],  # noqa: N803
    final_state: bool = False,
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """:func:`posteriors` by the log-space forward-backward recursions (the reference)."""
    return _posteriors_from(model, model.log_emissions(X, theta), final_state)


def _posteriors_from(
    model: PHMM, log_emis: NDArray[np.float64], final_state: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    log_alpha, ll = forward_log(model.startprob, model.transmat, log_emis)
    if final_state:
        ll = float(log_alpha[-1, -1])
    if not np.isfinite(ll):
        raise InvalidData(f"no path of the model explains the sequence of {len(log_emis)} "
                          "samples" + (" and ends in the last state" if final_state else ""))
    log_beta = backward_log(model.transmat, log_emis, final_state)
    gamma = np.exp(log_alpha + log_beta - ll)
    if log_emis.shape[0] < 2:
        return gamma, np.zeros_like(model.transmat), ll
    # xi_t(i, j) = alpha_t(i) A_ij b_j(x_t+1) beta_t+1(j) / p(X), summed over t
    v = log_emis[1:] + log_beta[1:]
    log_xi = log_alpha[:-1, :, None] + safe_log(model.transmat)[None] + v[:, None, :] - ll
    xi = np.exp(log_xi).sum(axis=0)
    return gamma, xi, ll


# ----------------------------------------------------------------------------- alignment, sampling


def uniform_alignment(length: int, n_states: int) -> NDArray[np.float64]:
    """The posteriors gamma (T, S) of the equal split of a sequence into S consecutive parts."""
    state = np.minimum((np.arange(length) * n_states) // length, n_states - 1)
    gamma = np.zeros((length, n_states))
    gamma[np.arange(length), state] = 1.0
    return gamma


def sample_phmm(
    model: PHMM, theta: ArrayLike, n_samples: int, rng: np.random.Generator
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Draw a sequence X (T, D) and its states (T,) from the model for a given theta."""
    if isinstance(n_samples, bool) or not isinstance(n_samples, int | np.integer) or n_samples < 1:
        raise InvalidParameter(f"n_samples must be an integer >= 1, got {n_samples!r}")
    means = model.means(theta)
    chol = np.linalg.cholesky(model.covars)
    states = np.empty(n_samples, dtype=np.int64)
    states[0] = rng.choice(model.n_states, p=model.startprob)
    for t in range(1, n_samples):
        states[t] = rng.choice(model.n_states, p=model.transmat[states[t - 1]])
    noise = rng.standard_normal((n_samples, model.n_dims))
    return means[states] + np.einsum("tde,te->td", chol[states], noise), states
