"""Directed exploration, Algorithm 1 of the thesis (Sec. 3.2): knowledge base, then ILC, then noise.

Every iteration runs exploration trials chosen by one of three strategies, then updates the
policy with PI2 over the N_b best trials of the whole history (:mod:`core.learning.pi2`):

0. knowledge base: iteration i <= N_kb runs the stored policy theta_kb_i (N_kb may be 0);
1. ILC: while the total cost keeps decreasing, the task's ILC step turns the parameters of the
   previous trial into new ones (``ilc_step``, problem specific: Eq. (68) on the task's error,
   then a least-squares fit of theta). The first ILC trial starts from the best trial so far;
   "decreasing" means that an ILC trial's total cost C is lower than that of the trial it was
   computed from;
2. random: from the first ILC trial that does not lower C on (or at once, without ``ilc_step``),
   ``rollouts_per_iteration`` trials theta ~ N(theta_i, Sigma), Sigma = std^2 I, for good.

Optional (off by default, a deviation from Algorithm 1's fixed Sigma): a diagonal shape of
Sigma adapted from the trials PI2 weights, Sigma = std^2 diag(s^2), in the manner of PI2-CMA
(Stulp & Sigaud 2012) but diagonal and with the history's N_b best trials. After every random
iteration, with eps_k = theta_k - theta_i (the policy the iteration explored around) over the N_b
best trials and w_k their PI2 weight averaged over the steps with PI2's (N + 1 - n) weights,
    v_j = sum_k w_k eps_kj^2 / std^2,   v normalised to mean 1,
    s_j^2 <- (1 - rate) s_j^2 + rate v_j,   normalised to mean 1, s_j clipped to [1/b, b].
Only the shape adapts (mean s^2 = 1): ``std`` and its decay still set the overall size. A
parameter whose moves the best trials made (and the cost rewarded) is explored more, one whose
moves failed less; with a cliff-edged cost (a spill) this keeps the search on the safe
parameters instead of spending every trial's noise on all of them alike.

Before the first iteration the initial policy theta_1 is run once (it is the first trial of the
history, and the trial that ILC starts from when N_kb = 0). While fewer than N_b trials exist,
theta_{i+1} = theta_1 (Algorithm 1). Without ``ilc_step`` and knowledge base this is plain PI2
with reuse of past trials.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from core.errors import InvalidParameter, ShapeMismatch
from core.learning.pi2 import PI2, pi2_probabilities
from core.learning.protocols import (
    PolicySearchProblem,
    best_trials,
    check_theta,
    total_cost,
)

__all__ = [
    "PHASE_KNOWLEDGE_BASE",
    "PHASE_ILC",
    "PHASE_RANDOM",
    "IlcStep",
    "DirectedExplorationConfig",
    "DirectedResult",
    "directed_exploration",
    "switch_iteration",
    "mean_switch_iteration",
]

PHASE_KNOWLEDGE_BASE = 0
PHASE_ILC = 1
PHASE_RANDOM = 2

IlcStep = Callable[[np.ndarray], np.ndarray]
"""The task's ILC step: parameters (D, M) of the last trial -> ILC-updated parameters (D, M)."""


@dataclass(frozen=True)
class DirectedExplorationConfig:
    """Learning parameters of Algorithm 1.

    Attributes:
        iterations: learning iterations after the initial trial.
        n_best: N_b, the number of best past trials that enter each PI2 update.
        exploration_std: std of the random exploration, Sigma = std^2 I [theta units].
        std_decay: factor applied to ``exploration_std`` after every random iteration
            (1: constant Sigma, as in Algorithm 1).
        rollouts_per_iteration: trials per random-exploration iteration (Algorithm 1: 1).
        h: PI2 temperature sharpness (10 as in Theodorou et al. 2010).
        evaluate_policy: also run the updated policy theta_{i+1} without noise every
            iteration and record its cost (not counted as a learning rollout).
        shape_rate: learning rate of the diagonal shape of Sigma (module docstring; 0: off,
            Sigma = std^2 I as in Algorithm 1).
        shape_bound: b, the shape factors s_j stay in [1/b, b].
    """

    iterations: int = 50
    n_best: int = 10
    exploration_std: float = 1.0
    std_decay: float = 1.0
    rollouts_per_iteration: int = 1
    h: float = 10.0
    evaluate_policy: bool = True
    shape_rate: float = 0.0
    shape_bound: float = 3.0

    def __post_init__(self) -> None:
        for name in ("iterations", "n_best", "rollouts_per_iteration"):
            if getattr(self, name) < 1:
                raise InvalidParameter(f"{name} must be >= 1, got {getattr(self, name)}")
        if not self.exploration_std >= 0:
            raise InvalidParameter(f"exploration_std must be >= 0, got {self.exploration_std}")
        if not 0 < self.std_decay <= 1:
            raise InvalidParameter(f"std_decay must be in (0, 1], got {self.std_decay}")
        if not self.h > 0:
            raise InvalidParameter(f"h must be > 0, got {self.h}")
        if not 0 <= self.shape_rate <= 1:
            raise InvalidParameter(f"shape_rate must be in [0, 1], got {self.shape_rate}")
        if not self.shape_bound >= 1:
            raise InvalidParameter(f"shape_bound must be >= 1, got {self.shape_bound}")


@dataclass(frozen=True)
class DirectedResult:
    """What a run of Algorithm 1 did, per iteration i = 1 .. I.

    Attributes:
        theta: (D, M) final policy.
        initial_cost: total cost of theta_1 (the initial trial).
        phase: (I,) strategy code per iteration (0 knowledge base, 1 ILC, 2 random).
        trial_cost: (I,) mean total cost of the iteration's trials.
        best_cost: (I,) lowest total cost of any trial so far.
        policy_cost: (I,) total cost of the updated policy theta_{i+1} without noise
            (NaN when ``evaluate_policy`` is off).
        rollouts: (I,) learning trials run so far, the initial trial included.
        thetas: (H, D, M) parameters of every trial, in order.
        costs: (H, N + 1) their per-step costs.
        exploration_shape: (D, M) the shape factors s of Sigma at the end (all 1 without
            ``shape_rate``).
    """

    theta: np.ndarray
    initial_cost: float
    phase: np.ndarray
    trial_cost: np.ndarray
    best_cost: np.ndarray
    policy_cost: np.ndarray
    rollouts: np.ndarray
    thetas: np.ndarray
    costs: np.ndarray
    exploration_shape: np.ndarray

    @property
    def switch_iteration(self) -> int | None:
        """First iteration (1-based) that ran random exploration, or None if none did."""
        return switch_iteration(self.phase)


def switch_iteration(phase: np.ndarray) -> int | None:
    """First iteration (1-based) of a run whose phase is random exploration.

    Args:
        phase: (I,) strategy code per iteration (:data:`PHASE_KNOWLEDGE_BASE`,
            :data:`PHASE_ILC`, :data:`PHASE_RANDOM`).

    Returns:
        The iteration, or None if the run never switched to random exploration (in JSON:
        null; never a made-up iteration such as I + 1).

    Raises:
        ShapeMismatch: ``phase`` is not one-dimensional.
    """
    phase = np.asarray(phase)
    if phase.ndim != 1:
        raise ShapeMismatch(f"phase must be (I,), got {phase.shape}")
    hits = np.flatnonzero(phase == PHASE_RANDOM)
    return int(hits[0]) + 1 if hits.size else None


def mean_switch_iteration(switches: Sequence[int | None]) -> float | None:
    """Mean switch iteration over the runs that switched; None if none did.

    Runs that never switched (None) are left out of the mean, not counted as I + 1 or 1;
    report how many switched beside it.
    """
    hit = [s for s in switches if s is not None]
    return float(np.mean(hit)) if hit else None


@dataclass
class _State:
    """Mutable bookkeeping of one run (private; the result is frozen)."""

    theta: np.ndarray
    thetas: list[np.ndarray]
    costs: list[np.ndarray]
    use_random: bool
    ilc_from: int  # history index of the trial the next ILC step starts from
    std: float
    shape: np.ndarray  # (D, M) factors s_j on std

    def totals(self) -> np.ndarray:
        return total_cost(np.stack(self.costs))


def _check_knowledge_base(kb: Sequence[np.ndarray], shape: tuple[int, ...]) -> list[np.ndarray]:
    out = [check_theta(t, "knowledge-base policy") for t in kb]
    for k, t in enumerate(out):
        if t.shape != shape:
            raise ShapeMismatch(f"knowledge-base policy {k} has shape {t.shape}, need {shape}")
    return out


def _explore(
    i: int,
    state: _State,
    kb: list[np.ndarray],
    ilc_step: IlcStep | None,
    config: DirectedExplorationConfig,
    rng: np.random.Generator,
) -> tuple[int, np.ndarray]:
    """Choose the strategy of iteration i (0-based) and return (phase, thetas (K, D, M))."""
    if i < len(kb):
        return PHASE_KNOWLEDGE_BASE, kb[i][None]
    if ilc_step is not None and not state.use_random:
        start = state.thetas[state.ilc_from]
        theta = check_theta(ilc_step(start.copy()), "ILC theta")
        if theta.shape != start.shape:
            raise ShapeMismatch(f"ilc_step returned shape {theta.shape}, need {start.shape}")
        return PHASE_ILC, theta[None]
    state.use_random = True
    k = config.rollouts_per_iteration
    noise = rng.standard_normal((k, *state.theta.shape)) * (state.std * state.shape)
    return PHASE_RANDOM, state.theta[None] + noise


def directed_exploration(
    problem: PolicySearchProblem,
    config: DirectedExplorationConfig,
    rng: np.random.Generator,
    *,
    knowledge_base: Sequence[np.ndarray] = (),
    ilc_step: IlcStep | None = None,
    on_iteration: Callable[[int, dict[str, float]], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> DirectedResult:
    """Run Algorithm 1 (PI2 with knowledge base and ILC-directed exploration).

    Args:
        problem: the task as a learner sees it (theta_1, Psi, rollout).
        config: learning parameters.
        rng: source of the exploration noise.
        knowledge_base: N_kb policies (D, M) of known, similar tasks, tried first.
        ilc_step: the task's ILC step, or None to skip the ILC phase.
        on_iteration: called after every iteration i (1-based) with "iteration", "phase",
            "trial_cost", "best_cost", "policy_cost", "rollouts".
        should_stop: polled before each iteration; True ends the run early.

    Returns:
        The per-iteration record and the final policy.
    """
    kb = _check_knowledge_base(knowledge_base, problem.theta0.shape)
    pi2 = PI2(n_best=config.n_best, h=config.h)
    theta1 = problem.theta0
    c0 = problem.evaluate(theta1[None])
    state = _State(
        theta1, [theta1], [c0[0]], False, 0, config.exploration_std, np.ones_like(theta1)
    )
    rows: list[dict[str, float]] = []
    for i in range(config.iterations):
        if should_stop is not None and should_stop():
            break
        phase, thetas = _explore(i, state, kb, ilc_step, config, rng)
        costs = problem.evaluate(thetas)
        _record_trials_and_decay(state, phase, thetas, costs, config)
        explored_around = state.theta
        state.theta = _update_policy(state, pi2, problem, theta1)
        if phase == PHASE_RANDOM and config.shape_rate > 0:
            _adapt_shape(state, explored_around, config)
        rows.append(_row(i + 1, phase, costs, state, problem, config))
        if on_iteration is not None:
            on_iteration(i + 1, rows[-1])
    return _result(state, float(total_cost(c0)[0]), rows)


def _record_trials_and_decay(
    state: _State,
    phase: int,
    thetas: np.ndarray,
    costs: np.ndarray,
    config: DirectedExplorationConfig,
) -> None:
    """Add trials to the history; after ILC decide whether C still decreases; decay Sigma."""
    start_cost = float(state.totals()[state.ilc_from])
    state.thetas.extend(thetas)
    state.costs.extend(costs)
    if phase == PHASE_ILC:
        if float(total_cost(costs)[0]) < start_cost:
            state.ilc_from = len(state.thetas) - 1
        else:
            state.use_random = True
    elif phase == PHASE_KNOWLEDGE_BASE:
        state.ilc_from = int(np.argmin(state.totals()))
    else:
        state.std *= config.std_decay


def _adapt_shape(state: _State, mean: np.ndarray, config: DirectedExplorationConfig) -> None:
    """The diagonal shape of Sigma from the PI2-weighted moves of the N_b best trials."""
    costs = np.stack(state.costs)
    keep = best_trials(total_cost(costs), config.n_best)
    eps = np.stack(state.thetas)[keep] - mean
    p = pi2_probabilities(costs[keep], config.h)  # (K, N)
    t = (p.shape[1] - np.arange(p.shape[1])).astype(float)
    w = p @ t / t.sum()
    v = np.einsum("k,kdm->dm", w, eps * eps)
    if not np.mean(v) > 0:
        return
    s2 = (1.0 - config.shape_rate) * state.shape**2 + config.shape_rate * v / np.mean(v)
    b = config.shape_bound
    state.shape = np.clip(np.sqrt(s2 / np.mean(s2)), 1.0 / b, b)


def _update_policy(
    state: _State, pi2: PI2, problem: PolicySearchProblem, theta1: np.ndarray
) -> np.ndarray:
    """PI2 over the N_b best trials; theta_1 while fewer than N_b trials exist."""
    if len(state.thetas) < pi2.n_best:
        return theta1
    return pi2.update(state.theta, np.stack(state.thetas), np.stack(state.costs), problem.psi)


def _row(
    iteration: int,
    phase: int,
    costs: np.ndarray,
    state: _State,
    problem: PolicySearchProblem,
    config: DirectedExplorationConfig,
) -> dict[str, float]:
    policy = float("nan")
    if config.evaluate_policy:
        policy = float(total_cost(problem.evaluate(state.theta[None]))[0])
    return {
        "iteration": float(iteration),
        "phase": float(phase),
        "trial_cost": float(np.mean(total_cost(costs))),
        "best_cost": float(np.min(state.totals())),
        "policy_cost": policy,
        "rollouts": float(len(state.thetas)),
    }


def _result(state: _State, initial_cost: float, rows: list[dict[str, float]]) -> DirectedResult:
    def col(key: str) -> np.ndarray:
        return np.array([r[key] for r in rows], dtype=float)

    return DirectedResult(
        theta=state.theta,
        initial_cost=initial_cost,
        phase=col("phase").astype(int),
        trial_cost=col("trial_cost"),
        best_cost=col("best_cost"),
        policy_cost=col("policy_cost"),
        rollouts=col("rollouts").astype(int),
        thetas=np.stack(state.thetas),
        costs=np.stack(state.costs),
        exploration_shape=state.shape,
    )
