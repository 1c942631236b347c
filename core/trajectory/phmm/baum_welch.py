"""Training a PHMM: Baum-Welch EM with theta known per sequence (Appendix A).

Training maximises the penalised log-likelihood

    J = sum_n log p(X_n | theta_n) - 1/2 sum_i tr(Sigma_i^{-1} (c I + lambda W_i W_i^T)),

c = ``covar_reg`` [m^2] keeps covariances regular, lambda = ``w_ridge`` keeps W determined when
the thetas do not span P dimensions. This penalty is conjugate: for fixed responsibilities the
best [W_i b_i] is a ridge regression that does not depend on Sigma_i, and the best Sigma_i is
then in closed form, so each M-step maximises J exactly and EM never lowers J. With c = lambda = 0
J is the plain log-likelihood.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter
from core.trajectory.phmm.alignment import START_KINDS, alignment, random_alignment
from core.trajectory.phmm.model import (
    PHMM,
    check_sequences,
    check_topology,
    posteriors,
    uniform_alignment,
)

__all__ = [
    "PHMMFit",
    "em",
    "SufficientStats",
    "e_step",
    "initial_phmm",
    "m_step",
    "penalty",
    "train_phmm",
]


@dataclass(frozen=True)
class PHMMFit:
    """The result of :func:`train_phmm`.

    Attributes:
        model: the trained PHMM.
        objective: J after initialisation and after each EM iteration [nats], (n_iter + 1,).
        log_likelihood: the plain training log-likelihood of the same models [nats].
        converged: whether the gain in J fell below ``tol`` before ``n_iter`` iterations.
        start_objectives: the final J of every start tried [nats], NaN for a dropped one.
        start_kinds: what each start was (a name of ``START_KINDS`` or ``"random"``).
        best_start: the index of the start this fit came from.
    """

    model: PHMM
    objective: NDArray[np.float64]
    log_likelihood: NDArray[np.float64]
    converged: bool
    start_objectives: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    start_kinds: tuple[str, ...] = ()
    best_start: int = 0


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
    gammas: Sequence[NDArray] | None = None,
) -> PHMM:
    """Start of EM: the M-step on a hard alignment of the sequences to the states.

    Emissions come from the M-step on the alignment (``gammas``, (T_n, S) each; by default
    each sequence split into S equal consecutive parts, one per state); pi and A from the
    topology (left-right: stay probability 1 - S / mean length, ergodic: 0.9 on the diagonal).

    Raises:
        InvalidData: a state that the alignment gives no sample.
    """
    if gammas is None:
        gammas = [uniform_alignment(x.shape[0], n_states) for x in sequences]
    stats = _empty_stats(n_states, sequences[0].shape[1], thetas.shape[1])
    for x, th, gamma in zip(sequences, thetas, gammas, strict=True):
        _accumulate(stats, gamma, x, th)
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


def _check_starts(starts: Sequence[str], restarts: int, rng: np.random.Generator | None) -> None:
    bad = [k for k in starts if k not in START_KINDS]
    if bad or (not starts and restarts == 0):
        raise InvalidParameter(f"starts {list(starts)!r} must be a non-empty list of "
                               f"{START_KINDS} (or restarts > 0)")
    if isinstance(restarts, bool) or not isinstance(restarts, int | np.integer) or restarts < 0:
        raise InvalidParameter(f"restarts must be an integer >= 0, got {restarts!r}")
    if restarts and rng is None:
        raise InvalidParameter(f"restarts={restarts} random starts need an rng "
                               "(numpy.random.Generator)")


def em(
    model: PHMM,
    sequences: Sequence[NDArray],
    thetas: NDArray,
    n_iter: int,
    tol: float,
    covar_reg: float,
    w_ridge: float,
) -> PHMMFit:
    """Baum-Welch from ``model``: E-step, M-step until J gains less than ``tol`` [nats].

    Raises:
        InvalidData: when a state comes to explain no sample.
    """
    topology = model.topology
    stats = e_step(model, sequences, thetas)
    lls = [stats.log_likelihood]
    objective = [stats.log_likelihood + penalty(model, covar_reg, w_ridge)]
    converged = False
    for _ in range(n_iter):
        model = m_step(stats, topology, covar_reg, w_ridge)
        stats = e_step(model, sequences, thetas)
        lls.append(stats.log_likelihood)
        objective.append(stats.log_likelihood + penalty(model, covar_reg, w_ridge))
        if objective[-1] - objective[-2] < tol:
            converged = True
            break
    return PHMMFit(model, np.array(objective), np.array(lls), converged)


def train_phmm(
    sequences: Sequence[ArrayLike],
    thetas: ArrayLike,
    n_states: int,
    topology: str = "left-right",
    n_iter: int = 30,
    tol: float = 1e-3,
    covar_reg: float = 1e-5,
    w_ridge: float = 1e-4,
    starts: Sequence[str] = START_KINDS,
    restarts: int = 0,
    rng: np.random.Generator | None = None,
) -> PHMMFit:
    """Baum-Welch EM for {pi, A, W, b, Sigma} with theta known per sequence (Appendix A).

    Driver over named steps: for every start (:mod:`core.trajectory.phmm.alignment`), the
    first model (:func:`initial_phmm`) and :func:`em`; the fit with the highest final J wins
    (ties: the earlier start). A start whose alignment or EM leaves a state without samples
    is dropped (its J is NaN in ``start_objectives``).

    Args:
        sequences: N sequences (T_n, D), lengths may differ; T_n >= S for left-right.
        thetas: (N, P) the parameter of each sequence.
        n_states: S.
        topology: ``"left-right"`` or ``"ergodic"``.
        n_iter: most EM iterations per start.
        tol: stop when J gains less than this [nats].
        covar_reg: c [m^2] (module docstring).
        w_ridge: lambda [theta unit^2 ... as counts] (module docstring).
        starts: deterministic starts, from :data:`START_KINDS`, in this order.
        restarts: random alignments tried after them (:func:`random_alignment`).
        rng: draws the random alignments (needed when restarts > 0).

    Returns:
        The best start's model, with its J and log-likelihood per iteration and the final J
        of every start.

    Raises:
        InvalidParameter: on bad settings; InvalidData / ShapeMismatch: on bad sequences,
        or when every start leaves a state without samples.
    """
    check_topology(topology)
    _check_training_parameters(n_states, n_iter, tol, covar_reg, w_ridge)
    _check_starts(starts, restarts, rng)
    xs, th = check_sequences(sequences, thetas)
    if topology == "left-right" and min(x.shape[0] for x in xs) < n_states:
        raise InvalidData(f"a left-right model with {n_states} states needs T_n >= {n_states}")
    kinds = [*starts, *["random"] * restarts]
    fits: list[PHMMFit | None] = []
    errors: list[InvalidData] = []
    for kind in kinds:
        try:
            if kind == "random":
                assert rng is not None
                gammas = random_alignment([x.shape[0] for x in xs], n_states, rng)
            else:
                gammas = alignment(kind, xs, n_states)
            model = initial_phmm(xs, th, n_states, topology, covar_reg, w_ridge, gammas)
            fits.append(em(model, xs, th, n_iter, tol, covar_reg, w_ridge))
        except InvalidData as exc:
            fits.append(None)
            errors.append(exc)
    if all(f is None for f in fits):
        raise errors[0]
    final = np.array([-np.inf if f is None else f.objective[-1] for f in fits])
    best = int(np.argmax(final))  # the first of equal ones
    chosen = fits[best]
    assert chosen is not None
    return replace(chosen, start_objectives=np.where(np.isinf(final), np.nan, final),
                   start_kinds=tuple(kinds), best_start=best)
