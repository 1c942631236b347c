"""The plant of a rollout: the arm carries the cup along the path in MuJoCo, the liquid sloshes.

A timing t(sigma) (from :class:`~core.experiments.liquid.policy.SpeedPolicy`) becomes the
commanded joint motion q(sigma(t)), q'(sigma) sigma_dot and its inverse-dynamics torques on the
arm's 1 ms grid (at rest before the start and after arrival; the joint path q(sigma) is the IK
of the path at ``plant.ik_points`` samples, pinocchio keeping the cup upright, a cubic spline
between). The arm executes it in MuJoCo under its torque-limited servos (the servos of
:meth:`core.sim.cup_arm.CupArm.execute`, the iiwa 14's joint torques), K rollouts in time chunks
that each end at a rollout's own horizon (:mod:`.execution`); a joint over the iiwa's velocity
limit triggers a safety stop, and the trial counts as failed. The cup's accelerometer
(a - g in the cup's frame), averaged over each slosh step dt, drives the slosh pendulum
(:mod:`core.sim.slosh`, vectorised RK4 in numpy), whose wall height the spill sensor reads as
U_s(t). The simulation runs ``plant.settle`` seconds past arrival, so liquid that spills after
a hard stop counts. A commanded start or stop at speed is therefore not an impulse: the motors
spread it over the few milliseconds their torque allows, and the liquid feels that.
(:meth:`CupPlant.cup_motion` keeps the commanded, kinematic cup motion for comparison.)
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field, fields

import numpy as np
from scipy.interpolate import CubicSpline

from core.errors import ExperimentError
from core.experiments.liquid.config import LiquidConfig
from core.experiments.liquid.execution import execute_chunked
from core.sim.cup_arm import CupArm, IkResult, PathDynamics, ServoGains
from core.sim.slosh import SloshParams, simulate_slosh

__all__ = ["CupTrials", "CupPlant", "IK_POSITION_TOLERANCE", "IK_TILT_TOLERANCE", "IK_ITERATIONS",
           "IK_DAMPING", "ROLLOUT_THREADS", "ik_misses"]

IK_POSITION_TOLERANCE = 1e-5
"""[m] largest IK position error at which a point of the cup's path counts as reached."""
IK_TILT_TOLERANCE = 1e-4
"""[rad] largest tilt of the cup from upright at which a point counts as reached."""
IK_ITERATIONS = 200
"""Gauss-Newton steps per sample of the plant's IK (:meth:`core.sim.cup_arm.CupArm.ik`)."""
IK_DAMPING = 1e-8
"""[m^2] damping of the plant's IK."""
ROLLOUT_THREADS = max(1, min(4, os.cpu_count() or 1))
"""MuJoCo threads (one MjData each) a batch of rollouts runs on; results do not depend on it."""


def ik_misses(res: IkResult) -> np.ndarray:
    """(P,) whether each IK sample misses the cup's position or keeps it tilted."""
    tilted = res.orientation_error > IK_TILT_TOLERANCE
    return (res.position_error > IK_POSITION_TOLERANCE) | tilted


@dataclass(frozen=True)
class CupTrials:
    """What K simulated transfers did.

    Attributes:
        duration: (K,) time to reach the end of the path [s].
        step_voltage: (K, N + S) max U_s per cost step (sigma bins, then settle bins) [V].
        max_voltage: (K,) max U_s over the whole trial [V].
        max_wall: (K,) highest surface elevation at the wall [m].
        spilled: (K,) max U_s > U_0.
        row_steps: (K,) MuJoCo arm steps of each rollout (its horizon); the slosh takes one
            step per ``arm_substeps``.
        velocity_ratio: (K,) max |q'| / the iiwa 14's joint velocity limit of the executed motion.
        torque_ratio: (K,) max |tau| / the torque limit (1: a motor saturated).
        tracking_error: (K,) largest distance of the executed cup from the commanded one [m]
            (up to a safety stop).
        max_tilt: (K,) largest tilt of the cup's axis from the vertical [rad].
        stopped: (K,) a joint exceeded its velocity limit and the arm made a safety stop
            (counted as a spill: the sensor reads U_max from then on).
    """

    duration: np.ndarray
    step_voltage: np.ndarray
    max_voltage: np.ndarray
    max_wall: np.ndarray
    spilled: np.ndarray
    row_steps: np.ndarray
    velocity_ratio: np.ndarray
    torque_ratio: np.ndarray
    tracking_error: np.ndarray
    max_tilt: np.ndarray
    stopped: np.ndarray

    @property
    def steps(self) -> int:
        """MuJoCo arm steps simulated, summed over K."""
        return int(np.sum(self.row_steps))

    def take(self, rows: np.ndarray) -> CupTrials:
        """The trials of ``rows`` (an index array into K), in that order."""
        return CupTrials(*(getattr(self, f.name)[rows] for f in fields(self)))


@dataclass(frozen=True)
class CupPlant:
    """The arm along the cup's path, as functions of a timing t(sigma).

    Every method takes the timing of K rollouts on the grid ``sigma``: ``t_sigma`` (K, J + 1)
    the time t(sigma) [s] and ``rate`` (K, J + 1) sigma_dot there [1/s].

    Attributes:
        config: the experiment configuration (its plant, cup and costs groups).
        sigma: (J + 1,) sigma grid of the path.
        path: (J + 1, 3) the cup's path y(sigma) [m].
        tangent: (J + 1, 3) dy/dsigma [m].
        arm: the arm (MuJoCo plant, pinocchio IK).
        joints: (J + 1, 7) joint path q(sigma) carrying the cup upright along ``path`` [rad].
        joints_ds: (J + 1, 7) dq/dsigma [rad].
        dynamics: the inverse-dynamics terms along the joint path.
    """

    config: LiquidConfig
    path: np.ndarray
    sigma: np.ndarray = field(init=False)
    tangent: np.ndarray = field(init=False)
    arm: CupArm = field(init=False)
    joints: np.ndarray = field(init=False)
    joints_ds: np.ndarray = field(init=False)
    dynamics: PathDynamics = field(init=False)

    def __post_init__(self) -> None:
        c = self.config.plant
        sigma = np.linspace(0.0, 1.0, c.path_steps + 1)
        set_ = object.__setattr__
        set_(self, "sigma", sigma)
        set_(self, "tangent", np.gradient(self.path, sigma, axis=0))
        arm = CupArm(ServoGains(c.servo_bandwidth_hz))
        spline = self._joint_spline(arm)
        q, dq, ddq = spline(sigma), spline(sigma, 1), spline(sigma, 2)
        set_(self, "arm", arm)
        set_(self, "joints", q)
        set_(self, "joints_ds", dq)
        set_(self, "dynamics", arm.path_dynamics(q, dq, ddq))

    def _joint_spline(self, arm: CupArm) -> CubicSpline:
        """q(sigma): IK at ``ik_points`` samples of the path, a cubic spline in sigma between."""
        idx = np.linspace(0, self.sigma.size - 1, self.config.plant.ik_points).round()
        idx = idx.astype(int)
        res = arm.ik(self.path[idx], iterations=IK_ITERATIONS, damping=IK_DAMPING,
                     tol=1e-20)
        if ik_misses(res).any():
            raise ExperimentError(f"IK misses the cup path by {res.position_error.max():.2e} m "
                                  f"(tilt {res.orientation_error.max():.2e} rad)")
        return CubicSpline(self.sigma[idx], res.q)

    def cup_motion(self, t_sigma: np.ndarray, rate: np.ndarray) -> dict[str, np.ndarray]:
        """The commanded cup on the time grid t_k = k dt, k = 0 .. n - 1 (rest before and after).

        Returns:
            "t" (n,), "sigma" (K, n) (1 after arrival), "velocity" (K, n, 3) [m/s],
            "accel" (K, n, 3) [m/s^2] held over [t_k - dt, t_k) (first entry: from rest at
            t = -dt), "duration" (K,) [s].
        """
        c = self.config.plant
        duration = t_sigma[:, -1]
        t = np.arange(int(np.ceil((duration.max() + c.settle) / c.dt)) + 1) * c.dt
        k = len(t_sigma)
        sig, vel = np.ones((k, t.size)), np.zeros((k, t.size, 3))
        for i in range(k):
            moving = t <= duration[i]
            s = np.interp(t[moving], t_sigma[i], self.sigma)
            sig[i, moving] = s
            r = np.interp(s, self.sigma, rate[i])
            tan = np.stack([np.interp(s, self.sigma, self.tangent[:, d]) for d in range(3)], -1)
            vel[i, moving] = tan * r[:, None]
        accel = np.diff(vel, axis=1, prepend=0.0) / c.dt
        return {"t": t, "sigma": sig, "velocity": vel, "accel": accel, "duration": duration}

    def arm_reference(self, t_sigma: np.ndarray, rate: np.ndarray) -> dict[str, np.ndarray]:
        """The commanded joint motion on the arm's time grid (what the servos are given).

        Arm step i (i = 0 .. n S - 1, S = ``arm_substeps``, h = dt / S) ends at
        tau_i = (i + 1) h - dt, so the S steps of slosh step k end at t_k (the cup rests
        before t = 0 and after arrival, as in :meth:`cup_motion`).

        Returns:
            "q" (K, n S, 7) [rad], "qd" (K, n S, 7) [rad/s], "tau_ff" (K, n S, 7) [N m], the
            commanded "cup" position (K, n S, 3) [m], the "gravity" torques there (K, n S, 7)
            [N m], "duration" (K,) [s], "t_sigma" (K, J + 1) the time t(sigma) [s].
        """
        c = self.config.plant
        n = int(np.ceil((t_sigma[:, -1].max() + c.settle) / c.dt)) + 1
        ref = self.reference_span(t_sigma, rate, 0, n * c.arm_substeps)
        return {**ref, "duration": t_sigma[:, -1], "t_sigma": t_sigma}

    def reference_span(self, t_sigma: np.ndarray, rate: np.ndarray, start: int,
                       stop: int) -> dict[str, np.ndarray]:
        """The commanded joint motion of arm steps start .. stop - 1 (:meth:`arm_reference`).

        Every sample is computed on its own (s'' from the step before), so a span equals the
        same steps of the whole reference exactly.

        Returns:
            "q", "qd", "tau_ff", "cup", "gravity" as in :meth:`arm_reference`, each
            (K, stop - start, .).
        """
        c = self.config.plant
        duration = t_sigma[:, -1]
        h = c.dt / c.arm_substeps
        lo = max(start - 1, 0)
        tau = (np.arange(lo, stop) + 1) * h - c.dt
        sig = np.empty((len(t_sigma), tau.size))
        sd = np.zeros_like(sig)
        for i in range(len(t_sigma)):
            sig[i] = np.interp(tau, t_sigma[i], self.sigma)  # 0 before the start, 1 after
            moving = (tau >= 0) & (tau <= duration[i])
            sd[i, moving] = np.interp(sig[i, moving], self.sigma, rate[i])
        sdd = (np.diff(sd, axis=1, prepend=0.0) if start == 0 else np.diff(sd, axis=1)) / h
        sig, sd = sig[:, start - lo:], sd[:, start - lo:]
        j, w = self._grid_weights(sig)
        j1, w1 = j + 1, 1.0 - w
        at = lambda a: a[j] * w1 + a[j1] * w  # noqa: E731 (linear in sigma)
        d = self.dynamics
        sd_, sdd_, g = sd[..., None], sdd[..., None], at(d.g)
        tau_ff = at(d.a) * sdd_ + at(d.b) * sd_ ** 2 + at(d.d) * sd_ + g
        return {"q": at(self.joints), "qd": at(self.joints_ds) * sd_, "tau_ff": tau_ff,
                "cup": at(self.path), "gravity": g}

    def _grid_weights(self, sig: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Left sample index and weight of sigma values on the uniform sigma grid."""
        x = np.clip(sig, 0.0, 1.0) * (self.sigma.size - 1)
        j = np.minimum(x.astype(int), self.sigma.size - 2)
        return j, (x - j)[..., None]

    def horizon(self, duration: np.ndarray) -> np.ndarray:
        """(K,) slosh steps of each rollout alone: to arrival plus ``plant.settle``.

        A batch is simulated to its longest horizon; every figure of a rollout is read over
        its own, so a rollout gives the same result alone or in any batch.
        """
        c = self.config.plant
        return (np.ceil((np.asarray(duration) + c.settle) / c.dt) + 1).astype(int)

    def simulate(self, t_sigma: np.ndarray, rate: np.ndarray,
                 slosh: SloshParams | None = None) -> CupTrials:
        """Run K transfers: the arm executes the motion, the liquid feels the cup's accelerometer.

        The commanded joint motion (:meth:`arm_reference`) goes to the arm's torque-limited
        servos (:func:`~.execution.execute_chunked`, MuJoCo, ``ROLLOUT_THREADS`` threads; a
        joint over its velocity limit makes a safety stop: the servos hold the pose of that
        instant, the arm brakes, the sensor reads U_max from then on); the cup's specific
        force, averaged over each slosh step, drives the slosh model (:func:`simulate_slosh`,
        g_eff = -(a - g) in the cup's frame); the spill sensor reads its wall height. Each
        rollout is read over its own :meth:`horizon`.

        Args:
            t_sigma: (K, J + 1) time t(sigma) [s].
            rate: (K, J + 1) sigma_dot [1/s].
            slosh: the cup and liquid to simulate (default ``config.cup``'s; another fill
                level or damping is a perturbed plant for the same arm motion).

        Returns:
            Durations, per-step sensor peaks, spill flags, what the arm did.
        """
        c = self.config
        substeps, dt = c.plant.arm_substeps, c.plant.dt
        duration = t_sigma[:, -1]
        horizon = self.horizon(duration)
        arm_steps = horizon * substeps
        run = execute_chunked(
            self.arm, lambda rows, a, b: self.reference_span(t_sigma[rows], rate[rows], a, b),
            arm_steps, substeps, self.joints[0], ROLLOUT_THREADS)
        accel = run.specific_force
        params = c.cup.slosh() if slosh is None else slosh
        accel[..., 2] -= params.gravity  # simulate_slosh's g_eff = -accel - g e_z = -(a - g)
        trace = simulate_slosh(accel, dt, params)
        u = trace.voltage[:, 1:]  # the state after each held acceleration
        t = np.arange(u.shape[1]) * dt
        sigma = np.array([np.interp(t, tn, self.sigma) for tn in t_sigma])
        step = self._step_index(t, sigma, duration)
        per_step = np.zeros((len(u), c.costs.cost_steps + c.costs.settle_steps))
        beyond = np.arange(u.shape[1])[None] >= horizon[:, None]  # past a rollout's horizon
        stopped = np.arange(u.shape[1])[None] * substeps >= run.stop[:, None]
        u[stopped] = params.u_max  # an aborted transfer is a failed one (module docstring)
        u[beyond] = 0.0
        for i in range(len(u)):
            np.maximum.at(per_step[i], step[i], u[i])
        peak = u.max(axis=1)
        wall = np.where(beyond, -np.inf, trace.wall[:, 1:])
        return CupTrials(duration, per_step, peak, np.max(wall, axis=1),
                         peak > params.threshold, run.steps, run.velocity_ratio,
                         run.torque_ratio, run.tracking_error, run.max_tilt,
                         run.stop < arm_steps)

    def _step_index(self, t: np.ndarray, sigma: np.ndarray, duration: np.ndarray) -> np.ndarray:
        """Cost step of every time sample (K, n): sigma bin while moving, then settle bin."""
        c = self.config.costs
        moving = np.minimum((sigma * c.cost_steps).astype(int), c.cost_steps - 1)
        after = (t[None] - duration[:, None]) / self.config.plant.settle * c.settle_steps
        settle = c.cost_steps + np.clip(after.astype(int), 0, c.settle_steps - 1)
        return np.where(t[None] <= duration[:, None], moving, settle)

    def arm_path(self, n: int = 200) -> tuple[np.ndarray, np.ndarray]:
        """Joint path (n, 7) [rad] carrying the cup along the path, and its IK error [m]."""
        idx = np.linspace(0, self.sigma.size - 1, n).round().astype(int)
        res = self.arm.ik(self.path[idx])
        return res.q, res.position_error
