"""Parametric hidden Markov models (Wilson & Bobick 1999; thesis Appendix A, Eq. (81)-(84)).

Notation (used the same way in :mod:`core.recognition`):

- S states, D observation dimensions, P parameter dimensions, T samples of one sequence.
- x_t (D,) an observation (here: the hand position on the frame clock [m]); X (T, D).
- theta (P,) the global parameter of a sequence (here: the object position [m]).
- State i emits N(x; mu_i(theta), Sigma_i) with mu_i(theta) = W_i theta + b_i, W (S, D, P),
  b (S, D), Sigma (S, D, D) full covariances. pi (S,) start, A (S, S) transitions, Eq. (84):
  lambda = {pi, A, B, W, b}. With W = 0 the model is a Gaussian HMM (Eq. (83)).
- Topology ``"left-right"``: pi = e_0, A[i, i] + A[i, i + 1] = 1, the last state absorbing
  (EM keeps the zeros of pi and A). ``"ergodic"``: all entries free.

Training (Baum-Welch with theta known per sequence) maximises the penalised log-likelihood

    J = sum_n log p(X_n | theta_n) - 1/2 sum_i tr(Sigma_i^{-1} (c I + lambda W_i W_i^T)),

c = ``covar_reg`` [m^2] keeps covariances regular, lambda = ``w_ridge`` keeps W determined when
the thetas do not span P dimensions. This penalty is conjugate: for fixed responsibilities the
best [W_i b_i] is a ridge regression that does not depend on Sigma_i, and the best Sigma_i is
then in closed form, so each M-step maximises J exactly and EM never lowers J. With c = lambda = 0
J is the plain log-likelihood.

Recognition estimates theta by EM as Wilson & Bobick do: with the state posteriors gamma fixed,
the expected log-likelihood is quadratic in theta and its maximiser is

    theta = (sum gamma_ti W_i^T Sigma_i^-1 W_i)^-1 sum gamma_ti W_i^T Sigma_i^-1 (x_t - b_i),

sums over t and i.

The forward algorithm runs in log space: log alpha_t(j) = logsumexp_i (log alpha_{t-1}(i) +
log A_ij) + log b_j(x_t), exact for every state however unlikely (no underflow to zero); a
left-right A has two terms per state, combined by logaddexp.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter, ShapeMismatch

__all__ = [
    "TOPOLOGIES",
    "PHMM",
    "PHMMFit",
    "SufficientStats",
    "ThetaEstimate",
    "check_sequences",
    "gaussian_log_emissions",
    "logsumexp",
    "forward_log",
    "is_bidiagonal",
    "backward_log",
    "posteriors",
    "initial_phmm",
    "e_step",
    "m_step",
    "penalty",
    "train_phmm",
    "estimate_theta",
    "sample_phmm",
]

TOPOLOGIES = ("left-right", "ergodic")
_LOG_2PI = float(np.log(2.0 * np.pi))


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
        _check_topology(self.topology)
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
        return self.W @ _check_theta(theta, self.n_params) + self.b

    def log_emissions(self, X: ArrayLike, theta: ArrayLike) -> NDArray[np.float64]:  # noqa: N803
        """Per-frame log N(x_t; mu_i(theta), Sigma_i), (T, S) (:func:`gaussian_log_emissions`)."""
        return gaussian_log_emissions(_check_x(X, self.n_dims), self.means(theta), self.covars)

    def log_likelihood(self, X: ArrayLike, theta: ArrayLike) -> float:  # noqa: N803
        """The log-likelihood log p(X | theta, lambda) by the forward algorithm [nats]."""
        return forward_log(self.startprob, self.transmat, self.log_emissions(X, theta))[1]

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


@dataclass(frozen=True)
class PHMMFit:
    """The result of :func:`train_phmm`.

    Attributes:
        model: the trained PHMM.
        objective: J after initialisation and after each EM iteration [nats], (n_iter + 1,).
        log_likelihood: the plain training log-likelihood of the same models [nats].
        converged: whether the gain in J fell below ``tol`` before ``n_iter`` iterations.
    """

    model: PHMM
    objective: NDArray[np.float64]
    log_likelihood: NDArray[np.float64]
    converged: bool


@dataclass(frozen=True)
class SufficientStats:
    """Expected sufficient statistics of one E-step, summed over sequences.

    Attributes:
        start: sum_n gamma_n0 (S,).
        trans: sum_n,t xi_nt (S, S).
        occupancy: G_i = sum gamma_ti (S,).
        zz: sum_n (sum_t gamma_nti) z_n z_n^T, z_n = [theta_n; 1], (S, P+1, P+1).
        xz: sum_n (sum_t gamma_nti x_t) z_n^T, (S, D, P+1).
        xx: sum_t gamma_ti x_t x_t^T, (S, D, D).
        log_likelihood: sum_n log p(X_n | theta_n) under the E-step's model [nats].
    """

    start: NDArray[np.float64]
    trans: NDArray[np.float64]
    occupancy: NDArray[np.float64]
    zz: NDArray[np.float64]
    xz: NDArray[np.float64]
    xx: NDArray[np.float64]
    log_likelihood: float


@dataclass(frozen=True)
class ThetaEstimate:
    """theta estimated from one sequence by EM (:func:`estimate_theta`).

    Attributes:
        theta: (P,) the estimate.
        log_likelihood: log p(X | theta) [nats].
        information: (P, P) sum gamma W^T Sigma^-1 W at the estimate (observed information of
            the complete data; its inverse approximates the estimate's covariance).
        n_iter: EM iterations run.
    """

    theta: NDArray[np.float64]
    log_likelihood: float
    information: NDArray[np.float64]
    n_iter: int


# ----------------------------------------------------------------------------- checks


def _check_topology(topology: str) -> None:
    if topology not in TOPOLOGIES:
        raise InvalidParameter(f"topology={topology!r} is unknown; allowed: {TOPOLOGIES}")


def _check_x(X: ArrayLike, n_dims: int | None = None) -> NDArray[np.float64]:  # noqa: N803
    x = np.asarray(X, dtype=np.float64)
    if x.ndim != 2 or x.shape[0] < 1 or (n_dims is not None and x.shape[1] != n_dims):
        want = f"(T, {n_dims})" if n_dims is not None else "(T, D)"
        raise ShapeMismatch(f"a sequence must have shape {want} with T >= 1, got {x.shape}")
    if not np.all(np.isfinite(x)):
        raise InvalidData("a sequence holds NaN or inf")
    return x


def _check_theta(theta: ArrayLike, n_params: int) -> NDArray[np.float64]:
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
    xs = [_check_x(sequences[0])]
    xs += [_check_x(s, xs[0].shape[1]) for s in sequences[1:]]
    th = np.asarray(thetas, dtype=np.float64)
    if th.ndim != 2 or th.shape[0] != len(xs):
        raise ShapeMismatch(f"thetas must have shape ({len(xs)}, P), got {th.shape}")
    if not np.all(np.isfinite(th)):
        raise InvalidData("thetas hold NaN or inf")
    return xs, th


# ----------------------------------------------------------------------------- emissions, forward


def gaussian_log_emissions(
    X: NDArray[np.float64], means: NDArray[np.float64], covars: NDArray[np.float64]  # noqa: N803
) -> NDArray[np.float64]:
    """Per-frame log densities log N(x_t; mu_i, Sigma_i), (T, S), by Cholesky factors.

    Args:
        X: (T, D) observations.
        means: (S, D).
        covars: (S, D, D) symmetric positive definite.

    Raises:
        InvalidData: if a covariance is not positive definite.
    """
    try:
        chol = np.linalg.cholesky(covars)
    except np.linalg.LinAlgError:
        bad = [i for i in range(len(covars)) if np.any(np.linalg.eigvalsh(covars[i]) <= 0)]
        raise InvalidData(f"covariances of states {bad} are not positive definite") from None
    inv_chol = np.linalg.inv(chol)  # (S, D, D), lower triangular
    z = np.einsum("sde,ste->std", inv_chol, X[None] - means[:, None])
    log_det = 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(axis=1)
    return -0.5 * (np.einsum("std,std->ts", z, z) + log_det[None] + X.shape[1] * _LOG_2PI)


def logsumexp(a: NDArray[np.float64], axis: int = -1) -> NDArray[np.float64]:
    """Stable log-sum-exp along an axis; all -inf gives -inf without a warning."""
    m = np.max(a, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        out = np.log(np.sum(np.exp(a - m), axis=axis, keepdims=True)) + m
    return np.squeeze(out, axis=axis)


def _log(p: NDArray[np.float64]) -> NDArray[np.float64]:
    with np.errstate(divide="ignore"):
        return np.log(p)


def forward_log(
    startprob: NDArray[np.float64], transmat: NDArray[np.float64], log_emis: NDArray[np.float64]
) -> tuple[NDArray[np.float64], float]:
    """The forward algorithm in log space.

    Args:
        startprob: pi (S,).
        transmat: A (S, S).
        log_emis: (T, S) log b_i(x_t).

    Returns:
        log alpha (T, S) and log p(X) = logsumexp(log alpha_{T-1}) [nats].
    """
    log_alpha = np.empty_like(log_emis)
    log_alpha[0] = _log(startprob) + log_emis[0]
    log_trans = _log(transmat)
    if is_bidiagonal(transmat):
        stay, move = np.diag(log_trans), np.diag(log_trans, 1)
        for t in range(1, log_emis.shape[0]):
            prev = log_alpha[t - 1]
            log_alpha[t, 0] = prev[0] + stay[0]
            log_alpha[t, 1:] = np.logaddexp(prev[1:] + stay[1:], prev[:-1] + move)
            log_alpha[t] += log_emis[t]
    else:
        for t in range(1, log_emis.shape[0]):
            log_alpha[t] = logsumexp(log_alpha[t - 1][:, None] + log_trans, axis=0) + log_emis[t]
    return log_alpha, float(logsumexp(log_alpha[-1]))


def backward_log(
    transmat: NDArray[np.float64], log_emis: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The backward algorithm in log space: log beta (T, S), log beta_{T-1} = 0."""
    log_beta = np.zeros_like(log_emis)
    log_trans = _log(transmat)
    bidiagonal = is_bidiagonal(transmat)
    stay, move = np.diag(log_trans), np.diag(log_trans, 1)
    for t in range(log_emis.shape[0] - 2, -1, -1):
        v = log_emis[t + 1] + log_beta[t + 1]
        if bidiagonal:
            log_beta[t, -1] = stay[-1] + v[-1]
            log_beta[t, :-1] = np.logaddexp(stay[:-1] + v[:-1], move + v[1:])
        else:
            log_beta[t] = logsumexp(log_trans + v[None], axis=1)
    return log_beta


def is_bidiagonal(transmat: NDArray[np.float64]) -> bool:
    """Whether A only stays or moves one state on (the left-right structure)."""
    upper = np.eye(transmat.shape[0], dtype=bool) | np.eye(transmat.shape[0], k=1, dtype=bool)
    return bool(np.all(transmat[~upper] == 0.0))


def posteriors(
    model: PHMM, X: NDArray[np.float64], theta: NDArray[np.float64]  # noqa: N803
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """State posteriors gamma (T, S), expected transitions sum_t xi_t (S, S), log p(X | theta)."""
    log_emis = model.log_emissions(X, theta)
    log_alpha, ll = forward_log(model.startprob, model.transmat, log_emis)
    log_beta = backward_log(model.transmat, log_emis)
    gamma = np.exp(log_alpha + log_beta - ll)
    if X.shape[0] < 2:
        return gamma, np.zeros_like(model.transmat), ll
    # xi_t(i, j) = alpha_t(i) A_ij b_j(x_t+1) beta_t+1(j) / p(X), summed over t
    v = log_emis[1:] + log_beta[1:]
    log_xi = log_alpha[:-1, :, None] + _log(model.transmat)[None] + v[:, None, :] - ll
    xi = np.exp(log_xi).sum(axis=0)
    return gamma, xi, ll


# ----------------------------------------------------------------------------- EM steps


def _initial_transitions(n_states: int, topology: str, mean_length: float) -> tuple:
    if topology == "left-right":
        stay = max(0.0, 1.0 - n_states / mean_length)
        stay = min(stay, 0.95)
        transmat = np.diag(np.full(n_states, stay)) + np.diag(np.full(n_states - 1, 1 - stay), 1)
        transmat[-1, -1] = 1.0
        startprob = np.zeros(n_states)
        startprob[0] = 1.0
        return startprob, transmat
    stay = 0.9 if n_states > 1 else 1.0
    transmat = np.full((n_states, n_states), (1 - stay) / max(n_states - 1, 1))
    np.fill_diagonal(transmat, stay)
    return np.full(n_states, 1.0 / n_states), transmat


def _uniform_alignment(length: int, n_states: int) -> NDArray[np.float64]:
    """The posteriors gamma (T, S) of the equal split of a sequence into S consecutive parts."""
    state = np.minimum((np.arange(length) * n_states) // length, n_states - 1)
    gamma = np.zeros((length, n_states))
    gamma[np.arange(length), state] = 1.0
    return gamma


def _accumulate(
    stats: dict[str, NDArray[np.float64]],
    gamma: NDArray[np.float64],
    X: NDArray[np.float64],  # noqa: N803
    theta: NDArray[np.float64],
) -> None:
    z = np.append(theta, 1.0)
    occ = gamma.sum(axis=0)
    stats["occupancy"] += occ
    stats["zz"] += occ[:, None, None] * np.outer(z, z)[None]
    stats["xz"] += (gamma.T @ X)[:, :, None] * z[None, None, :]
    stats["xx"] += np.einsum("ts,td,te->sde", gamma, X, X)


def _empty_stats(n_states: int, n_dims: int, n_params: int) -> dict[str, NDArray[np.float64]]:
    return {
        "start": np.zeros(n_states),
        "trans": np.zeros((n_states, n_states)),
        "occupancy": np.zeros(n_states),
        "zz": np.zeros((n_states, n_params + 1, n_params + 1)),
        "xz": np.zeros((n_states, n_dims, n_params + 1)),
        "xx": np.zeros((n_states, n_dims, n_dims)),
    }


def e_step(model: PHMM, sequences: Sequence[NDArray], thetas: NDArray) -> SufficientStats:
    """Expected sufficient statistics under ``model`` (forward-backward per sequence)."""
    stats = _empty_stats(model.n_states, model.n_dims, model.n_params)
    total = 0.0
    for x, th in zip(sequences, thetas, strict=True):
        gamma, xi, ll = posteriors(model, x, th)
        stats["start"] += gamma[0]
        stats["trans"] += xi
        _accumulate(stats, gamma, x, th)
        total += ll
    return SufficientStats(log_likelihood=total, **stats)


def _regression(
    stats: SufficientStats, covar_reg: float, w_ridge: float
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The exact maximiser of J over (W, b, Sigma) given the statistics (module docstring)."""
    s, d, p1 = stats.xz.shape
    ridge = np.diag(np.append(np.full(p1 - 1, w_ridge), 0.0))
    W = np.empty((s, d, p1 - 1))  # noqa: N806
    b = np.empty((s, d))
    covars = np.empty((s, d, d))
    for i in range(s):
        if stats.occupancy[i] <= 0.0:
            raise InvalidData(f"state {i} explains no sample; use fewer states than {s}")
        try:
            z = np.linalg.solve(stats.zz[i] + ridge, stats.xz[i].T).T  # (D, P+1)
        except np.linalg.LinAlgError:
            raise InvalidData(
                f"state {i}: the thetas do not determine W (singular); set w_ridge > 0"
            ) from None
        w, bias = z[:, :-1], z[:, -1]
        resid = stats.xx[i] - z @ stats.xz[i].T - stats.xz[i] @ z.T + z @ stats.zz[i] @ z.T
        cov = (resid + w_ridge * w @ w.T + covar_reg * np.eye(d)) / stats.occupancy[i]
        W[i], b[i], covars[i] = w, bias, 0.5 * (cov + cov.T)
    return W, b, covars


def m_step(
    stats: SufficientStats, topology: str, covar_reg: float, w_ridge: float
) -> PHMM:
    """The PHMM maximising J for the statistics: pi, A by counts, [W b] and Sigma in closed form.

    Zeros of a left-right pi and A stay zero (their expected counts are zero).
    """
    startprob = stats.start / stats.start.sum()
    rows = stats.trans.sum(axis=1, keepdims=True)
    free = rows[:-1] if topology == "left-right" else rows  # the last left-right row is fixed
    if np.any(free <= 0.0):
        bad = np.flatnonzero(free[:, 0] <= 0.0).tolist()
        raise InvalidData(f"states {bad} are never left in the training set; use fewer states")
    transmat = stats.trans / np.where(rows > 0, rows, 1.0)
    if topology == "left-right":
        transmat[-1] = 0.0
        transmat[-1, -1] = 1.0
    W, b, covars = _regression(stats, covar_reg, w_ridge)  # noqa: N806
    return PHMM(startprob, transmat, W, b, covars, topology)


def penalty(model: PHMM, covar_reg: float, w_ridge: float) -> float:
    """-1/2 sum_i tr(Sigma_i^-1 (c I + lambda W_i W_i^T)), the regulariser of J [nats]."""
    reg = covar_reg * np.eye(model.n_dims)[None] + w_ridge * model.W @ np.swapaxes(model.W, 1, 2)
    return float(-0.5 * np.trace(np.linalg.solve(model.covars, reg), axis1=1, axis2=2).sum())


def initial_phmm(
    sequences: Sequence[NDArray],
    thetas: NDArray,
    n_states: int,
    topology: str,
    covar_reg: float,
    w_ridge: float,
) -> PHMM:
    """Start of EM: each sequence split into S equal consecutive parts, one per state.

    Emissions come from the M-step on this hard alignment; pi and A from the topology
    (left-right: stay probability 1 - S / mean length, ergodic: 0.9 on the diagonal).
    """
    stats = _empty_stats(n_states, sequences[0].shape[1], thetas.shape[1])
    for x, th in zip(sequences, thetas, strict=True):
        _accumulate(stats, _uniform_alignment(x.shape[0], n_states), x, th)
    hard = SufficientStats(start=np.ones(n_states), trans=np.eye(n_states),
                           log_likelihood=0.0, **{k: stats[k] for k in ("occupancy", "zz", "xz",
                                                                         "xx")})
    W, b, covars = _regression(hard, covar_reg, w_ridge)  # noqa: N806
    mean_length = float(np.mean([x.shape[0] for x in sequences]))
    startprob, transmat = _initial_transitions(n_states, topology, mean_length)
    return PHMM(startprob, transmat, W, b, covars, topology)


def _check_training_parameters(
    n_states: int, n_iter: int, tol: float, covar_reg: float, w_ridge: float
) -> None:
    if isinstance(n_states, bool) or not isinstance(n_states, int | np.integer) or n_states < 1:
        raise InvalidParameter(f"n_states must be an integer >= 1, got {n_states!r}")
    if isinstance(n_iter, bool) or not isinstance(n_iter, int | np.integer) or n_iter < 0:
        raise InvalidParameter(f"n_iter must be an integer >= 0, got {n_iter!r}")
    for name, value in (("tol", tol), ("covar_reg", covar_reg), ("w_ridge", w_ridge)):
        if not np.isfinite(value) or value < 0:
            raise InvalidParameter(f"{name} must be finite and >= 0, got {value!r}")


def train_phmm(
    sequences: Sequence[ArrayLike],
    thetas: ArrayLike,
    n_states: int,
    topology: str = "left-right",
    n_iter: int = 30,
    tol: float = 1e-3,
    covar_reg: float = 1e-5,
    w_ridge: float = 1e-4,
) -> PHMMFit:
    """Baum-Welch EM for {pi, A, W, b, Sigma} with theta known per sequence (Appendix A).

    Driver over named steps: :func:`initial_phmm`, then repeated :func:`e_step` and
    :func:`m_step` until J gains less than ``tol`` or ``n_iter`` iterations ran.

    Args:
        sequences: N sequences (T_n, D), lengths may differ; T_n >= S for left-right.
        thetas: (N, P) the parameter of each sequence.
        n_states: S.
        topology: ``"left-right"`` or ``"ergodic"``.
        n_iter: most EM iterations.
        tol: stop when J gains less than this [nats].
        covar_reg: c [m^2] (module docstring).
        w_ridge: lambda [theta unit^2 ... as counts] (module docstring).

    Returns:
        The model after the last iteration, with J and the log-likelihood per iteration.

    Raises:
        InvalidParameter: on bad settings; InvalidData / ShapeMismatch: on bad sequences,
        or when a state explains no sample.
    """
    _check_topology(topology)
    _check_training_parameters(n_states, n_iter, tol, covar_reg, w_ridge)
    xs, th = check_sequences(sequences, thetas)
    if topology == "left-right" and min(x.shape[0] for x in xs) < n_states:
        raise InvalidData(f"a left-right model with {n_states} states needs T_n >= {n_states}")
    model = initial_phmm(xs, th, n_states, topology, covar_reg, w_ridge)
    stats = e_step(model, xs, th)
    lls = [stats.log_likelihood]
    objective = [stats.log_likelihood + penalty(model, covar_reg, w_ridge)]
    converged = False
    for _ in range(n_iter):
        candidate = m_step(stats, topology, covar_reg, w_ridge)
        new_stats = e_step(candidate, xs, th)
        model, stats = candidate, new_stats
        lls.append(stats.log_likelihood)
        objective.append(stats.log_likelihood + penalty(model, covar_reg, w_ridge))
        if objective[-1] - objective[-2] < tol:
            converged = True
            break
    return PHMMFit(model, np.array(objective), np.array(lls), converged)


# ----------------------------------------------------------------------------- recognition


def _theta_step(
    model: PHMM, X: NDArray[np.float64], gamma: NDArray[np.float64]  # noqa: N803
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The theta maximising the expected log-likelihood for fixed gamma (module docstring)."""
    prec_w = np.linalg.solve(model.covars, model.W)  # Sigma^-1 W, (S, D, P)
    occ = gamma.sum(axis=0)
    info = np.einsum("s,sdp,sdq->pq", occ, model.W, prec_w)
    resid = gamma.T @ X - occ[:, None] * model.b  # sum_t gamma_ti (x_t - b_i), (S, D)
    rhs = np.einsum("sdp,sd->p", prec_w, resid)
    return np.linalg.solve(info, rhs), info


def estimate_theta(
    model: PHMM,
    X: ArrayLike,  # noqa: N803
    starts: ArrayLike | None = None,
    n_iter: int = 50,
    tol: float = 1e-6,
) -> ThetaEstimate:
    """Estimate theta of one sequence by EM (Wilson & Bobick), keeping the best of several starts.

    EM on theta finds a local maximum. Two runs: one from the equal-split alignment (theta from
    aligning the sequence's S equal parts with the S states), one from the candidate in
    ``starts`` with the highest likelihood (a screen by one forward pass each, e.g. over the
    training thetas); the run with the higher log-likelihood is returned.

    Args:
        model: a trained PHMM with P >= 1.
        X: (T, D) the sequence.
        starts: optional (K, P) candidate initial thetas.
        n_iter: most EM iterations per start.
        tol: stop a run when the log-likelihood gains less than this [nats].

    Raises:
        InvalidParameter: if P = 0 or W carries no information on theta (singular matrix).
    """
    x = _check_x(X, model.n_dims)
    if model.n_params < 1:
        raise InvalidParameter("the model has no parameter to estimate (P = 0)")
    try:
        first, _ = _theta_step(model, x, _uniform_alignment(x.shape[0], model.n_states))
        initial = [first]
        if starts is not None:
            extra = np.asarray(starts, dtype=np.float64)
            if extra.ndim != 2 or extra.shape[1] != model.n_params:
                raise ShapeMismatch(
                    f"starts must have shape (K, {model.n_params}), got {extra.shape}"
                )
            screen = [model.log_likelihood(x, _check_theta(th, model.n_params)) for th in extra]
            initial.append(extra[int(np.argmax(screen))])
        runs = [_theta_em(model, x, th, n_iter, tol) for th in initial]
    except np.linalg.LinAlgError:
        raise InvalidParameter("W carries no information on theta: singular matrix") from None
    return max(runs, key=lambda r: r.log_likelihood)


def _theta_em(
    model: PHMM, x: NDArray[np.float64], theta: NDArray[np.float64], n_iter: int, tol: float
) -> ThetaEstimate:
    """One EM run on theta: posteriors at theta, then the closed-form theta step."""
    ll_prev, n_done, info = -np.inf, 0, np.zeros((model.n_params, model.n_params))
    while n_done < n_iter:
        n_done += 1
        gamma, _, ll = posteriors(model, x, theta)
        new_theta, info = _theta_step(model, x, gamma)
        if ll - ll_prev < tol:
            break
        ll_prev, theta = ll, new_theta
    return ThetaEstimate(theta, model.log_likelihood(x, theta), info, n_done)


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
