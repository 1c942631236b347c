"""The runner: ``series`` learning series per method, plain PI2 and directed exploration.

Plain PI2 is Algorithm 1 with random exploration only; directed exploration is Algorithm 1
with the task's ILC step and no knowledge base (N_kb = 0). Series s of method m draws from
SeedSequence([seed, m, s]), so a series gives the same result in any process or map.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from functools import partial
from typing import Any

import numpy as np

from core.errors import ExperimentError
from core.experiments.progress import ProgressCounter
from core.experiments.registry import SeriesMap
from core.experiments.replay import RolloutTap, planar_arm_replay, replay_due
from core.experiments.via_point.config import ViaPointConfig
from core.experiments.via_point.result import MethodCurves, ViaPointResult
from core.experiments.via_point.task import ViaPointTask
from core.learning import DirectedResult, directed_exploration

__all__ = ["run_via_point"]


def _run_series(
    task: ViaPointTask,
    method_index: int,
    series: int,
    emit: Callable[[dict[str, float]], None],
    should_stop: Callable[[], bool] | None,
) -> DirectedResult:
    """One learning series of one method."""
    c = task.config
    rng = np.random.default_rng(np.random.SeedSequence([c.seed, method_index, series]))
    ilc = task.ilc_step if c.methods[method_index] == "directed" else None
    tap = RolloutTap(task.costs)  # evaluate_policy: its last trial is the updated policy

    def on_iteration(i: int, row: dict[str, Any]) -> None:
        metrics = {**row, "cost_mean": row["policy_cost"], "method": float(method_index),
                   "series": float(series)}
        if replay_due(c.replay_every, i, c.learner.iterations) and tap.last is not None:
            q, _ = task.joints(tap.last[None])
            metrics["replay"] = planar_arm_replay(task.t, q[0], c.arm.link_length).to_dict()
        emit(metrics)

    return directed_exploration(
        replace(task.problem(), rollout=tap),
        c.learner.directed(),
        rng,
        ilc_step=ilc,
        on_iteration=on_iteration,
        should_stop=should_stop,
    )


def _series_job(
    config: ViaPointConfig,
    job: tuple[int, int],
    emit: Callable[[dict[str, float]], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> tuple[DirectedResult, list[dict[str, float]]]:
    """One series (method index, series index), self-contained so it can run in any process.

    Returns:
        The series' result and, when ``emit`` is None, its progress rows (else they were
        emitted as they came, and the list is empty).
    """
    rows: list[dict[str, float]] = []
    res = _run_series(ViaPointTask(config), *job, emit or rows.append, should_stop)
    return res, rows


def _curves(task: ViaPointTask, name: str, runs: list[DirectedResult]) -> MethodCurves:
    i = task.config.learner.iterations
    n, m = task.config.arm.n_links, task.config.dmp.n_basis

    def stack(key: str, dtype: type) -> np.ndarray:
        return np.array([getattr(r, key) for r in runs], dtype=dtype).reshape(len(runs), i)

    thetas = np.array([r.theta for r in runs]).reshape(len(runs), n, m)
    return MethodCurves(
        method=name,
        policy_cost=stack("policy_cost", float),
        trial_cost=stack("trial_cost", float),
        best_cost=stack("best_cost", float),
        phase=stack("phase", int),
        rollouts=stack("rollouts", int),
        initial_cost=np.array([r.initial_cost for r in runs], dtype=float),
        via_distance=np.array([task.via_distance(th) for th in thetas], dtype=float),
        final_theta=thetas,
    )


def run_via_point(
    config: ViaPointConfig,
    on_progress: Callable[[int, dict[str, float]], None] | None = None,
    *,
    should_stop: Callable[[], bool] | None = None,
    map_series: SeriesMap = map,
) -> ViaPointResult:
    """Learn the via-point task with plain PI2 and with directed exploration.

    Args:
        config: the experiment configuration.
        on_progress: called once per learning iteration, in order, with a running step count
            and {"iteration", "cost_mean" (policy cost after the update), "trial_cost",
            "best_cost", "policy_cost", "phase" (1 ILC, 2 random), "rollouts", "method"
            (index into ``config.methods``), "series"}, and "replay" (the policy's joint path)
            when ``config.replay_every`` asks for it. With the builtin ``map`` the calls
            come as each iteration ends; with another map, a series' calls come when it has
            finished (in series order, the same calls).
        should_stop: polled between iterations; True cancels (whole series are kept). Only
            with the builtin ``map``; a distributed map cancels its own tasks.
        map_series: how the ``len(methods) * series`` series are mapped (a
            :data:`~core.experiments.registry.SeriesMap`); each seeds itself from the config,
            so any map gives the same result.

    Returns:
        The learning curves, the paths before and after learning, and a summary.

    Raises:
        ExperimentError: if the run was cancelled before any series finished.
    """
    start = time.perf_counter()
    task = ViaPointTask(config)
    emit = ProgressCounter(on_progress)
    live = map_series is map
    job = partial(_series_job, config, emit=emit if live else None,
                  should_stop=should_stop if live else None)
    jobs = [(mi, s) for mi in range(len(config.methods)) for s in range(config.series)]

    runs: list[list[DirectedResult]] = [[] for _ in config.methods]
    cancelled, ran = False, len(config.methods)
    for (mi, _), (res, rows) in zip(jobs, map_series(job, jobs), strict=False):
        for row in rows:
            emit(row)
        if res.phase.size < config.learner.iterations:
            cancelled, ran = True, mi + 1
            break
        runs[mi].append(res)
    curves = [_curves(task, name, runs[mi]) for mi, name in enumerate(config.methods[:ran])]
    if not any(c.policy_cost.size for c in curves):
        raise ExperimentError("via-point run was cancelled before any learning series finished")
    last = next(c for c in reversed(curves) if c.final_theta.size)
    q_before, _ = task.joints(task.theta0[None])
    q_after, _ = task.joints(last.final_theta[:1])
    return ViaPointResult(
        config,
        tuple(curves),
        task.t,
        q_before[0],
        q_after[0],
        cancelled,
        time.perf_counter() - start,
        {"source": "built-in"} if task.placed is None
        else {"source": "recording", **task.placed.to_dict()},
    )
