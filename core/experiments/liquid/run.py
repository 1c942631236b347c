"""The runner: ``config.trials`` learning trials of Algorithm 1 on the liquid transfer.

Each trial runs Algorithm 1 (:func:`core.learning.directed_exploration`): the knowledge base,
then the ILC step (:mod:`.ilc`) while the total cost C keeps falling, then random exploration
with PI2 updates. Every rollout the learner asks for is recorded, so the ILC step reads the
sensor of the trial it starts from without running it again, and the handover
(``config.handover``) can pick the cheapest or the shortest trial the sensor called dry. The
trial's final evaluation rollout runs the handed-over policy again.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import lru_cache, partial
from typing import Any

import numpy as np

from core.errors import ExperimentError
from core.experiments.liquid.config import LiquidConfig
from core.experiments.liquid.plant import CupTrials
from core.experiments.liquid.result import LiquidResult
from core.experiments.liquid.task import LiquidTask
from core.experiments.progress import ProgressCounter
from core.experiments.registry import SeriesMap
from core.experiments.replay import cup_arm_replay, replay_due
from core.learning import PolicySearchProblem, directed_exploration, total_cost

__all__ = ["run_liquid"]


@dataclass
class _Recorder:
    """Per-trial log of every rollout the learner asked for (private, mutable)."""

    task: LiquidTask
    thetas: list[np.ndarray] = field(default_factory=list)
    trials: list[CupTrials] = field(default_factory=list)
    steps: int = 0

    def costs(self, thetas: np.ndarray) -> np.ndarray:
        trials = self.task.simulate(thetas)
        self.thetas.extend(np.asarray(thetas, float))
        self.trials.append(trials)
        self.steps += trials.steps
        return self.task.step_costs(trials)

    def ilc_step(self, theta: np.ndarray) -> np.ndarray:
        """ILC from the recorded sensor trace of the trial that ran theta (no new rollout)."""
        for k in range(len(self.thetas) - 1, -1, -1):
            if np.array_equal(self.thetas[k], theta):
                return self.task.ilc_from_sensor(theta, self._voltage(k))
        return self.task.ilc_step(theta)

    def _voltage(self, k: int) -> np.ndarray:
        sizes = np.cumsum([len(t.duration) for t in self.trials])
        batch = int(np.searchsorted(sizes, k, side="right"))
        offset = k - (sizes[batch - 1] if batch else 0)
        return self.trials[batch].step_voltage[offset]

    def best_dry_theta(self, fallback: np.ndarray, handover: str) -> np.ndarray:
        """The dry trial (sensor never over U_0) a "best_dry" or "shortest_dry" handover picks.

        "best_dry": lowest total cost C; "shortest_dry": shortest duration; ``fallback`` if
        every trial spilled.
        """
        spilled = np.concatenate([t.spilled for t in self.trials])
        key = (np.concatenate([t.duration for t in self.trials]) if handover == "shortest_dry"
               else total_cost(np.concatenate([self.task.step_costs(t) for t in self.trials])))
        if spilled.all():
            return fallback
        return self.thetas[int(np.argmin(np.where(spilled, np.inf, key)))]

    def last(self) -> tuple[float, bool, float]:
        t = self.trials[-1]
        return float(t.duration[-1]), bool(t.spilled[-1]), float(t.max_voltage[-1])


def _run_trial(task: LiquidTask, s: int, emit: Callable[[dict[str, float]], None],
               should_stop: Callable[[], bool] | None) -> dict[str, Any]:
    """One learning trial of Algorithm 1; returns its per-iteration record."""
    c = task.config
    rng = np.random.default_rng(np.random.SeedSequence([c.seed, s]))
    rec = _Recorder(task)
    problem = PolicySearchProblem(theta0=task.theta0, psi=task.psi, rollout=rec.costs)
    rows: list[dict[str, float]] = []

    def on_iteration(i: int, row: dict[str, float]) -> None:
        duration, spilled, peak = rec.last()
        rows.append({**row, "duration_s": duration, "spilled": float(spilled)})
        metrics: dict[str, Any] = {
            "iteration": float(i), "trial": float(s), "cost_mean": row["trial_cost"],
            "best_cost": row["best_cost"], "duration_s": duration, "phase": row["phase"],
            "spilled": float(spilled), "max_voltage": peak, "rollouts": row["rollouts"]}
        if replay_due(c.replay_every, i, c.learner.iterations):
            t_sigma, _ = task.timing(rec.thetas[-1][None])
            metrics["replay"] = cup_arm_replay(t_sigma[0], task.sigma, task.joints).to_dict()
        emit(metrics)

    res = directed_exploration(
        problem, c.learner.directed(), rng,
        knowledge_base=task.knowledge_base if c.learner.use_knowledge_base else (),
        ilc_step=rec.ilc_step if c.learner.use_ilc else None,
        on_iteration=on_iteration, should_stop=should_stop)
    theta = res.theta
    if c.handover != "policy":
        theta = rec.best_dry_theta(res.theta, c.handover)
    final = task.simulate(theta[None])
    policy = final if c.handover == "policy" else task.simulate(res.theta[None])
    dry = [float(t.duration[j]) for t in rec.trials for j in range(len(t.duration))
           if not t.spilled[j]]
    return {"rows": rows, "theta": theta, "thetas": res.thetas, "final": final, "policy": policy,
            "final_cost": float(total_cost(task.step_costs(final))[0]),
            "best_dry": min(dry) if dry else float("nan"),
            "steps": rec.steps + final.steps, "rollouts": len(rec.thetas) + 1}


def _trial_job(config: LiquidConfig, s: int,
               emit: Callable[[dict[str, float]], None] | None = None,
               should_stop: Callable[[], bool] | None = None
               ) -> tuple[dict[str, Any], list[dict[str, float]]]:
    """Trial ``s``, self-contained for any process; its progress rows if ``emit`` is None."""
    rows: list[dict[str, float]] = []
    return _run_trial(_task(config), s, emit or rows.append, should_stop), rows


@lru_cache(maxsize=2)
def _task(config: LiquidConfig) -> LiquidTask:
    """The task of ``config``, built once per process (seconds) and shared by its trials."""
    return LiquidTask(config)


def run_liquid(
    config: LiquidConfig,
    on_progress: Callable[[int, dict[str, float]], None] | None = None,
    *,
    should_stop: Callable[[], bool] | None = None,
    map_series: SeriesMap = map,
) -> LiquidResult:
    """Learn the speed profile of the liquid transfer with Algorithm 1, ``config.trials`` times.

    Args:
        config: the experiment configuration.
        on_progress: called once per learning iteration, in order, with a running step count
            and {"iteration", "trial", "cost_mean" (total cost of the iteration's rollout),
            "best_cost", "duration_s", "phase" (0 KB, 1 ILC, 2 RL), "spilled" (0/1),
            "max_voltage", "rollouts"}, and "replay" (the arm timed by that rollout) when
            ``config.replay_every`` asks for it.
        should_stop: polled between iterations; True cancels (whole trials are kept). Only
            with the builtin ``map``; a distributed map cancels its own tasks.
        map_series: how the trials are mapped (a :data:`~core.experiments.registry.SeriesMap`);
            each seeds itself from the config, so any map gives the same result. With a map
            other than the builtin one, a trial's progress calls come when it has finished.

    Returns:
        Learning curves, speed profiles (Fig. 35), durations, spills.

    Raises:
        ExperimentError: if the run was cancelled before any trial finished.
    """
    start = time.perf_counter()
    task = _task(config)
    emit = ProgressCounter(on_progress)

    live = map_series is map
    job = partial(_trial_job, config, emit=emit if live else None,
                  should_stop=should_stop if live else None)
    runs, cancelled = [], False
    for run, rows in map_series(job, range(config.trials)):
        for row in rows:
            emit(row)
        if len(run["rows"]) < config.learner.iterations:
            cancelled = True
            break
        runs.append(run)
    if not runs:
        raise ExperimentError("liquid run was cancelled before any learning trial finished")
    return _result(task, runs, cancelled, time.perf_counter() - start)


def _result(task: LiquidTask, runs: list[dict[str, Any]], cancelled: bool,
            wall: float) -> LiquidResult:
    c = task.config

    def col(key: str) -> np.ndarray:
        return np.array([[r[key] for r in run["rows"]] for run in runs], dtype=float)

    its = tuple(range(0, c.learner.iterations + 1, c.profile_every))
    sigma = np.linspace(0.0, 1.0, 101)
    profiles = np.array([[task.profile(run["thetas"][i]) for i in its] for run in runs])
    initial = task.simulate(task.theta0[None])
    initial_cost = float(total_cost(task.step_costs(initial))[0])
    kb = task.simulate(np.stack(task.knowledge_base))
    _, ik_err = task.arm_path()
    return LiquidResult(
        config=c, phase=col("phase").astype(int), cost=col("trial_cost"),
        best_cost=col("best_cost"), duration=col("duration_s"),
        spilled=col("spilled").astype(bool), initial_duration=float(initial.duration[0]),
        initial_cost=initial_cost,
        final_duration=np.array([r["final"].duration[0] for r in runs]),
        final_spilled=np.array([bool(r["final"].spilled[0]) for r in runs]),
        final_cost=np.array([r["final_cost"] for r in runs]),
        best_dry_duration=np.array([r["best_dry"] for r in runs]),
        policy_duration=np.array([r["policy"].duration[0] for r in runs]),
        policy_spilled=np.array([bool(r["policy"].spilled[0]) for r in runs]),
        rollouts=np.array([r["rollouts"] for r in runs]), profile_sigma=sigma,
        profile_iterations=its, profiles=profiles,
        final_profile=np.array([task.profile(r["theta"]) for r in runs]),
        final_theta=np.array([r["theta"] for r in runs]),
        knowledge_base_durations=kb.duration, ik_error_max=float(ik_err.max()),
        demonstration=({"source": "built-in"} if task.placed is None
                       else {"source": "recording", **task.placed.to_dict()}),
        sim_steps=int(sum(r["steps"] for r in runs)), cancelled=cancelled, wall_s=wall)
