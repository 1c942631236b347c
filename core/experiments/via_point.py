"""The multi-DOF via-point task (thesis Sec. 4.3, as in Theodorou, Buchli & Schaal 2010).

A 10-link planar arm (links 0.1 m) moves in 0.5 s from fully extended (q = 0) to the half-circle
configuration (:func:`core.sim.planar_arm.semicircle_configuration`); its tip should pass the via
point (0.5, 0.5) m at t = 300 ms. The policy is a joint-space DMP with 5 basis functions per
joint, theta = the forcing weights (10, 5), start and goal fixed by the task.

Cost per sample t_n = n dt, n = 0 .. N - 1 (Eqs. (77)-(78)):
    r(t) = sum_i (11 - i) (K_a q''_i(t)^2 + K_u theta_i^T theta_i) / sum_i (11 - i)
    r(t_300ms) += K_vp |x_vp - x(t_300ms)|^2,      terminal cost r(N + 1) = 0,
with K_a = 0.1, K_u = 0.5, K_vp = 1e8. Trials are kinematic: joint positions and accelerations
come from the DMP's affine map of the weights (:meth:`core.trajectory.dmp.DMP.linear_map`), the
tip from vectorised forward kinematics (equal to pinocchio's and MuJoCo's, tests/sim).

ILC step of Algorithm 1 (Eq. (68) with Eq. (79)): from the last trial's tip path x(t),
    e(t) = (x_vp - x(t)) exp(-(t - 0.3)^2 / sigma),  sigma = 0.05 (as printed: sigma in s^2),
    x_d(t) = kappa (x(t) + eta e(t + dt)),  kappa = 1, eta = 0.4;
joint path by Jacobian pseudo-inverse IK (pinocchio) started from the last trial's joints, then
the weights refitted by least squares on the DMP's position map (start and goal stay the task's).

DMP gains: alpha_z = 25, beta_z = 6.25 and alpha_x = 1 (not the library default ln 100): with
alpha_x = ln 100 the phase is 0.06 at 300 ms, the weights that reach the via point are ~10x
larger, and K_u theta^T theta swamps the task (the cost optimum then misses the via point by
~5 cm). With alpha_x = 1 the optimum passes within ~3 mm.

Compared: plain PI2 (Algorithm 1 with random exploration only) and directed exploration
(Algorithm 1 with the ILC step, no knowledge base: N_kb = 0), each over ``series`` seeds.
The learning defaults (std 5, decay 0.99, 10 trials per random iteration, N_b = 10) are those
that gave plain PI2 its lowest final cost in a small scan (std 5 / 10, decay 1 / 0.99,
N_b 5 / 10, 3 seeds); directed exploration uses the same ones.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import ExperimentError, InvalidParameter
from core.experiments.progress import ProgressCounter
from core.experiments.registry import SeriesMap
from core.experiments.replay import RolloutTap, check_replay_every, planar_arm_replay, replay_due
from core.learning import (
    PHASE_RANDOM,
    DirectedExplorationConfig,
    DirectedResult,
    PolicySearchProblem,
    directed_exploration,
    ilc_update,
)
from core.sim.planar_arm import PlanarArm, semicircle_configuration, tip_positions
from core.trajectory import DMP, Gains, GaussianBasis, LinearRollout

__all__ = [
    "METHODS",
    "ViaPointConfig",
    "ViaPointTask",
    "MethodCurves",
    "ViaPointResult",
    "run_via_point",
    "plot_via_point",
    "rollouts_to_reach",
]

METHODS = ("pi2", "directed")


@dataclass(frozen=True)
class ViaPointConfig:
    """Configuration of the via-point experiment (JSON-safe fields, all with defaults).

    Attributes:
        seed: root seed; series s of method m draws from SeedSequence([seed, m, s]).
        series: learning series per method (15 in the thesis).
        iterations: learning iterations per series.
        rollouts_per_iteration: trials per random-exploration iteration (both methods).
        n_best: N_b, best past trials reused by every PI2 update.
        exploration_std: std of the random exploration of the weights [weight units].
        std_decay: factor on the exploration std after every random iteration.
        h: PI2 temperature sharpness.
        methods: which of "pi2", "directed" to run.
        duration: movement time [s].
        dt: sample time [s].
        n_basis: basis functions per joint.
        alpha_x: DMP phase gain (see the module docstring).
        n_links: links of the arm.
        link_length: [m].
        via_point: (x, y) [m].
        via_time: [s].
        k_a: weight of squared joint accelerations [1/(rad/s^2)^2].
        k_u: weight of theta^T theta per sample.
        k_vp: weight of the squared via-point distance [1/m^2].
        ilc_sigma: width of the Gaussian weighting of the ILC error, Eq. (79) [s^2].
        ilc_kappa: ILC forgetting factor kappa.
        ilc_eta: ILC gain eta.
        ilc_lead: samples the ILC error is read ahead (Eq. (68): 1).
        ik_iterations: Gauss-Newton steps per sample of the pseudo-inverse IK.
        replay_every: add the policy's joint path to the progress report of iteration 1,
            of every k-th and of the last iteration (:mod:`core.experiments.replay`; 0: never).
    """

    seed: int = 0
    series: int = 15
    iterations: int = 200
    rollouts_per_iteration: int = 10
    n_best: int = 10
    exploration_std: float = 5.0
    std_decay: float = 0.99
    h: float = 10.0
    methods: tuple[str, ...] = METHODS
    duration: float = 0.5
    dt: float = 0.01
    n_basis: int = 5
    alpha_x: float = 1.0
    n_links: int = 10
    link_length: float = 0.1
    via_point: tuple[float, float] = (0.5, 0.5)
    via_time: float = 0.3
    k_a: float = 0.1
    k_u: float = 0.5
    k_vp: float = 1e8
    ilc_sigma: float = 0.05
    ilc_kappa: float = 1.0
    ilc_eta: float = 0.4
    ilc_lead: int = 1
    ik_iterations: int = 3
    replay_every: int = 0

    def __post_init__(self) -> None:
        check_replay_every(self.replay_every)
        unknown = [m for m in self.methods if m not in METHODS]
        if unknown or not self.methods:
            raise InvalidParameter(
                f"methods must be a non-empty subset of {METHODS}, got {self.methods}"
            )
        for name in ("series", "iterations", "rollouts_per_iteration", "n_best", "n_basis"):
            if getattr(self, name) < 1:
                raise InvalidParameter(f"{name} must be >= 1, got {getattr(self, name)}")
        if not 0 < self.via_time <= self.duration:
            raise InvalidParameter(
                f"via_time must be in (0, duration={self.duration}] s, got {self.via_time}"
            )
        if not 0 < self.dt <= self.duration / 2:
            raise InvalidParameter(f"dt must be in (0, duration / 2], got {self.dt}")
        if len(self.via_point) != 2:
            raise InvalidParameter(f"via_point must be (x, y), got {self.via_point}")
        for name in ("k_a", "k_u", "k_vp"):
            if not getattr(self, name) >= 0:
                raise InvalidParameter(f"{name} must be >= 0, got {getattr(self, name)}")
        for name in ("ilc_sigma", "alpha_x", "duration", "link_length"):
            if not getattr(self, name) > 0:
                raise InvalidParameter(f"{name} must be > 0, got {getattr(self, name)}")

    def learner_config(self) -> DirectedExplorationConfig:
        """The Algorithm 1 parameters shared by both methods."""
        return DirectedExplorationConfig(
            iterations=self.iterations,
            n_best=self.n_best,
            exploration_std=self.exploration_std,
            std_decay=self.std_decay,
            rollouts_per_iteration=self.rollouts_per_iteration,
            h=self.h,
            evaluate_policy=True,
        )


@dataclass(frozen=True)
class ViaPointTask:
    """The task as functions of the weights: trajectories, per-step costs, the ILC step.

    Attributes:
        config: the experiment configuration.
        arm: the planar arm (MuJoCo + pinocchio).
        dmp: the joint-space DMP (weights zero: the initial policy theta_1 = 0).
        linear: the DMP's affine map from weights to q, q', q'' on the sample grid.
    """

    config: ViaPointConfig
    arm: PlanarArm = field(init=False)
    dmp: DMP = field(init=False)
    linear: LinearRollout = field(init=False)

    def __post_init__(self) -> None:
        c = self.config
        gains = Gains(alpha_x=c.alpha_x)
        basis = GaussianBasis.along_phase(c.n_basis, gains.alpha_x)
        dmp = DMP(
            np.zeros((c.n_links, c.n_basis)),
            np.zeros(c.n_links),
            semicircle_configuration(c.n_links),
            c.duration,
            basis,
            np.zeros(c.n_basis),
            basis,
            gains,
        )
        object.__setattr__(self, "arm", PlanarArm(c.n_links, c.link_length))
        object.__setattr__(self, "dmp", dmp)
        object.__setattr__(self, "linear", dmp.linear_map(c.dt))

    @property
    def t(self) -> np.ndarray:
        """(N,) sample times [s]."""
        return self.linear.t

    @property
    def via_index(self) -> int:
        """Index of the sample at the via time."""
        return int(np.argmin(np.abs(self.t - self.config.via_time)))

    @property
    def psi(self) -> np.ndarray:
        """(N, M) basis features Psi(n) x(n) of the forcing term, the learner's activations."""
        return self.dmp.features(self.t)

    @property
    def joint_weights(self) -> np.ndarray:
        """(n,) (n + 1 - i) / sum_i (n + 1 - i): proximal joints weigh more, Eq. (77)."""
        w = np.arange(self.config.n_links, 0, -1, dtype=float)
        return w / w.sum()

    def joints(self, thetas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions and accelerations of K trials.

        Args:
            thetas: (K, n, M) weights.

        Returns:
            q (K, N, n) [rad] and q'' (K, N, n) [rad/s^2].
        """
        q, _, qdd = self.linear.apply(thetas)
        return q, qdd

    def costs(self, thetas: np.ndarray) -> np.ndarray:
        """Per-step costs of K trials, Eqs. (77)-(78); terminal cost 0.

        Args:
            thetas: (K, n, M) weights.

        Returns:
            (K, N + 1) costs.
        """
        c = self.config
        q, qdd = self.joints(thetas)
        size = np.sum(thetas**2, axis=2)  # (K, n)
        r = np.einsum("i,kti->kt", self.joint_weights, c.k_a * qdd**2 + c.k_u * size[:, None, :])
        miss = np.asarray(c.via_point) - tip_positions(q[:, self.via_index], c.link_length)
        r[:, self.via_index] += c.k_vp * np.sum(miss**2, axis=1)
        return np.concatenate([r, np.zeros((len(thetas), 1))], axis=1)

    def via_distance(self, theta: np.ndarray) -> float:
        """Distance [m] of the tip from the via point at the via time for weights (n, M)."""
        q, _ = self.joints(theta[None])
        tip = self.arm.tip_position(q[0, self.via_index])
        return float(np.linalg.norm(np.asarray(self.config.via_point) - tip))

    def ilc_error(self, tip: np.ndarray) -> np.ndarray:
        """Eq. (79): e(t) = (x_vp - x(t)) exp(-(t - t_vp)^2 / sigma), (N, 2) [m]."""
        c = self.config
        weight = np.exp(-((self.t - c.via_time) ** 2) / c.ilc_sigma)
        return (np.asarray(c.via_point) - tip) * weight[:, None]

    def inverse_kinematics(self, q_init: np.ndarray, x_target: np.ndarray) -> np.ndarray:
        """Jacobian pseudo-inverse IK per sample: q <- q + J^+(q) (x_d - x(q)) (pinocchio).

        Args:
            q_init: (N, n) joint path to start from [rad].
            x_target: (N, 2) desired tip path [m].

        Returns:
            (N, n) joint path.
        """
        q = np.array(q_init, dtype=float)
        for k in range(len(q)):
            for _ in range(self.config.ik_iterations):
                err = x_target[k] - self.arm.tip_position(q[k])
                q[k] += np.linalg.pinv(self.arm.tip_jacobian(q[k])) @ err
        return q

    def fit_weights(self, q: np.ndarray) -> np.ndarray:
        """Least-squares weights (n, M) whose DMP path is closest to q (N, n), start/goal fixed."""
        lin = self.linear
        w, *_ = np.linalg.lstsq(lin.position_matrix, q - lin.position_offset, rcond=None)
        return w.T

    def ilc_step(self, theta: np.ndarray) -> np.ndarray:
        """The ILC step of Algorithm 1: weights of the last trial -> ILC-updated weights.

        Args:
            theta: (n, M) weights of the last trial.

        Returns:
            (n, M) weights of the next exploration trial.
        """
        c = self.config
        q, _ = self.joints(theta[None])
        tip = tip_positions(q[0], c.link_length)
        target = ilc_update(tip, self.ilc_error(tip), c.ilc_kappa, c.ilc_eta, c.ilc_lead)
        return self.fit_weights(self.inverse_kinematics(q[0], target))

    def problem(self) -> PolicySearchProblem:
        """The task as a learner sees it: theta_1 = 0, Psi, and the batched cost function."""
        theta0 = np.zeros((self.config.n_links, self.config.n_basis))
        return PolicySearchProblem(theta0=theta0, psi=self.psi, rollout=self.costs)


@dataclass(frozen=True)
class MethodCurves:
    """Learning curves of one method over S series and I iterations.

    Attributes:
        method: "pi2" or "directed".
        policy_cost: (S, I) total cost of the policy after each update (no noise).
        trial_cost: (S, I) mean total cost of each iteration's trials.
        best_cost: (S, I) lowest total cost of any trial so far.
        phase: (S, I) strategy per iteration (1 ILC, 2 random).
        rollouts: (S, I) learning trials so far (the initial trial included).
        initial_cost: (S,) cost of theta_1.
        via_distance: (S,) tip distance from the via point at the via time after learning [m].
        final_theta: (S, n, M) learned weights.
    """

    method: str
    policy_cost: np.ndarray
    trial_cost: np.ndarray
    best_cost: np.ndarray
    phase: np.ndarray
    rollouts: np.ndarray
    initial_cost: np.ndarray
    via_distance: np.ndarray
    final_theta: np.ndarray

    @property
    def switch_iteration(self) -> np.ndarray:
        """(S,) first iteration (1-based) with random exploration per series."""
        return np.argmax(self.phase == PHASE_RANDOM, axis=1) + 1

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (arrays as lists)."""
        return {
            "method": self.method,
            "policy_cost": self.policy_cost.tolist(),
            "trial_cost": self.trial_cost.tolist(),
            "best_cost": self.best_cost.tolist(),
            "phase": self.phase.tolist(),
            "rollouts": self.rollouts.tolist(),
            "initial_cost": self.initial_cost.tolist(),
            "via_distance": self.via_distance.tolist(),
            "switch_iteration": self.switch_iteration.tolist(),
        }


def rollouts_to_reach(curves: MethodCurves, threshold: float) -> np.ndarray:
    """(S,) learning trials each series needed until its policy cost <= threshold (NaN: never)."""
    hit = curves.policy_cost <= threshold
    first = np.argmax(hit, axis=1)
    out = curves.rollouts[np.arange(len(first)), first].astype(float)
    out[~hit.any(axis=1)] = np.nan
    return out


@dataclass(frozen=True)
class ViaPointResult:
    """Everything one run of the experiment produced.

    Attributes:
        config: the configuration that ran.
        curves: per method (in ``config.methods`` order), the learning curves.
        t: (N,) sample times [s].
        q_before: (N, n) joint path of the initial policy [rad].
        q_after: (N, n) joint path learned by the first series of the last method [rad].
        cancelled: True if ``should_stop`` ended the run early (only whole series are kept).
        wall_s: wall time [s].
    """

    config: ViaPointConfig
    curves: tuple[MethodCurves, ...]
    t: np.ndarray
    q_before: np.ndarray
    q_after: np.ndarray
    cancelled: bool
    wall_s: float

    def method(self, name: str) -> MethodCurves:
        """The curves of method ``name``.

        Raises:
            InvalidParameter: if that method did not run.
        """
        for c in self.curves:
            if c.method == name:
                return c
        ran = [c.method for c in self.curves]
        raise InvalidParameter(f"method {name!r} did not run; ran {ran}")

    def summary(self) -> dict[str, Any]:
        """Final costs, switch iteration, via distance; threshold = 2 x PI2's final mean cost."""
        out: dict[str, Any] = {}
        names = [c.method for c in self.curves]
        threshold = None
        if "pi2" in names and self.method("pi2").policy_cost.size:
            threshold = 2.0 * float(np.mean(self.method("pi2").policy_cost[:, -1]))
        out["threshold"] = threshold
        for c in self.curves:
            final = c.policy_cost[:, -1] if c.policy_cost.size else np.array([np.nan])
            entry: dict[str, Any] = {
                "final_cost_mean": float(np.mean(final)),
                "final_cost_std": float(np.std(final)),
                "viapoint_distance_mm_mean": float(np.mean(c.via_distance) * 1e3),
                "viapoint_distance_mm_max": float(np.max(c.via_distance) * 1e3)
                if c.via_distance.size
                else None,
            }
            if threshold is not None:
                reach = rollouts_to_reach(c, threshold)
                entry["rollouts_to_threshold"] = _nanmean(reach)
                entry["series_reaching_threshold"] = int(np.sum(np.isfinite(reach)))
            if c.method == "directed":
                entry["switch_iteration_mean"] = float(np.mean(c.switch_iteration))
            out[c.method] = entry
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form: config, summary, curves, the before/after joint paths."""
        return {
            "config": asdict(self.config),
            "summary": self.summary(),
            "curves": [c.to_dict() for c in self.curves],
            "t": self.t.tolist(),
            "q_before": self.q_before.tolist(),
            "q_after": self.q_after.tolist(),
            "cancelled": self.cancelled,
            "wall_s": self.wall_s,
        }


def _nanmean(a: np.ndarray) -> float | None:
    return float(np.mean(a[np.isfinite(a)])) if np.any(np.isfinite(a)) else None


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
        if replay_due(c.replay_every, i, c.iterations) and tap.last is not None:
            q, _ = task.joints(tap.last[None])
            metrics["replay"] = planar_arm_replay(task.t, q[0], c.link_length).to_dict()
        emit(metrics)

    return directed_exploration(
        replace(task.problem(), rollout=tap),
        c.learner_config(),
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
    i = task.config.iterations
    n, m = task.config.n_links, task.config.n_basis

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
        if res.phase.size < config.iterations:
            cancelled, ran = True, mi + 1
            break
        runs[mi].append(res)
    curves = [_curves(task, name, runs[mi]) for mi, name in enumerate(config.methods[:ran])]
    if not any(c.policy_cost.size for c in curves):
        raise ExperimentError("via-point run was cancelled before any learning series finished")
    last = next(c for c in reversed(curves) if c.final_theta.size)
    q_before, _ = task.joints(np.zeros((1, config.n_links, config.n_basis)))
    q_after, _ = task.joints(last.final_theta[:1])
    return ViaPointResult(
        config,
        tuple(curves),
        task.t,
        q_before[0],
        q_after[0],
        cancelled,
        time.perf_counter() - start,
    )


def _draw_arm(ax: Any, task: ViaPointTask, q: np.ndarray, title: str) -> None:
    points = task.arm.replay(q)  # MuJoCo: what the user sees
    for k in range(0, len(points), 5):
        ax.plot(points[k, :, 0], points[k, :, 1], "-", color="0.6", lw=0.8)
    ax.plot(points[0, :, 0], points[0, :, 1], "-o", color="tab:blue", ms=2, lw=1.5)
    ax.plot(points[-1, :, 0], points[-1, :, 1], "-o", color="tab:green", ms=2, lw=1.5)
    ax.plot(points[:, -1, 0], points[:, -1, 1], "-", color="tab:red", lw=1.2, label="tip")
    k = task.via_index
    ax.plot(points[k, -1, 0], points[k, -1, 1], "o", color="tab:red", ms=4)
    vx, vy = task.config.via_point
    ax.plot([vx], [vy], "*", color="k", ms=12, label="via point")
    ax.set_aspect("equal")
    ax.set_title(title)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def plot_via_point(result: ViaPointResult, out_dir: Path) -> list[Path]:
    """Fig. 30: the arm before and after learning, and the cost curves (PNG, matplotlib Agg).

    Args:
        result: a finished run.
        out_dir: folder for the PNGs (created if missing).

    Returns:
        Paths of the written files: via_point_arm.png, via_point_cost.png.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    task = ViaPointTask(result.config)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    _draw_arm(axes[0], task, result.q_before, "initial trajectory")
    _draw_arm(axes[1], task, result.q_after, "after learning")
    axes[1].legend(loc="lower left", fontsize=8)
    arm_png = out_dir / "via_point_arm.png"
    fig.tight_layout()
    fig.savefig(arm_png, dpi=120)
    plt.close(fig)
    cost_png = out_dir / "via_point_cost.png"
    _plot_costs(result, cost_png, plt)
    return [arm_png, cost_png]


def _plot_costs(result: ViaPointResult, path: Path, plt: Any) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for c in result.curves:
        if not c.policy_cost.size:
            continue
        mean, std = c.policy_cost.mean(axis=0), c.policy_cost.std(axis=0)
        it = np.arange(1, mean.size + 1)
        line = axes[0].plot(it, mean, label=f"{c.method}: policy")[0]
        axes[0].plot(
            it,
            c.best_cost.mean(axis=0),
            ":",
            color=line.get_color(),
            lw=1,
            label=f"{c.method}: best trial so far",
        )
        axes[0].fill_between(
            it, np.maximum(mean - std, mean * 1e-3), mean + std, color=line.get_color(), alpha=0.25
        )
        axes[1].plot(c.rollouts.mean(axis=0), mean, color=line.get_color(), label=c.method)
        if c.method == "directed":
            switch = float(np.mean(c.switch_iteration))
            axes[0].axvline(
                switch,
                ls="--",
                color=line.get_color(),
                lw=1,
                label=f"switch to random (mean {switch:.1f})",
            )
    threshold = result.summary()["threshold"]
    if threshold is not None:
        axes[1].axhline(threshold, ls=":", color="k", lw=1, label="2 x PI2 final cost")
    for ax, xl in zip(axes, ("iteration", "learning rollouts"), strict=True):
        ax.set_yscale("log")
        ax.set_xlabel(xl)
        ax.set_ylabel("cost of the policy")
        ax.legend(fontsize=8)
    axes[0].set_title(f"mean +- std over {result.curves[0].policy_cost.shape[0]} series")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
