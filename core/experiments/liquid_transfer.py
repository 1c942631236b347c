"""Liquid transfer (thesis Sec. 4.4): learn the fastest speed profile that spills nothing.

The robot (:mod:`core.sim.cup_arm`, a 7-DOF arm of the LWR / iiwa class) carries a full cup from
a tray to the table along a demonstrated path. The path is fixed; only the speed is learned.

Demonstration. A kinaesthetic demonstration is generated: a smooth path through via points
(lift off the tray, over, down onto the table; 0.88 m) timed like a careful person over
``demo_duration`` (10 s): slow lift, faster transfer, slow set-down (three overlapping sin^2
speed bumps). It is encoded with the AL-DMP (:class:`core.trajectory.aldmp.ALDMP`); the arm
follows the AL-DMP's path by IK (pinocchio, :meth:`CupArm.ik`), which keeps the cup upright.

Policy. theta = the AL-DMP speed weights, rescaled: theta_j = v_j c_j (c_j the centre of basis
j), so sigma_dot(x) = 1 + sum_j theta_j psi_j(x) x / (c_j sum psi(x)) (Eq. (45)) and every
theta_j moves sigma_dot by about as much as itself [1/s]. This is the same function space as v
(a fixed linear change of coordinates) and lets one exploration std fit all parameters; the
near-end weights v_j are otherwise ~100x larger than the first ones (x = 0.01 at sigma = 1).

Trial (rollout). theta -> sigma_dot on a fine sigma grid (clamped at the AL-DMP's speed floor)
-> t(sigma) by quadrature -> the commanded joint motion q(sigma(t)), q'(sigma) sigma_dot and
its inverse-dynamics torques on the arm's 1 ms grid (at rest before the start and after
arrival; the joint path q(sigma) is the IK of the path at ``ik_points`` samples, a cubic spline
between) -> the arm executes it in MuJoCo under its torque-limited servos
(:meth:`CupArm.execute`: the iiwa 14's joint torques; a joint over the iiwa's velocity limit
triggers a safety stop, and the trial counts as failed) -> the cup's accelerometer (a - g in
the cup's frame), averaged over each slosh step dt -> the slosh pendulum (:mod:`core.sim.slosh`,
vectorised RK4 in numpy; checked against MuJoCo in tests/sim/test_slosh.py) -> spill-sensor
voltage U_s(t). The simulation runs ``settle`` seconds past arrival, so liquid that spills
after a hard stop counts. A commanded start or stop at speed is therefore not an impulse: the
motors spread it over the few milliseconds their torque allows, and the liquid feels that.
(:meth:`LiquidTask.cup_motion` keeps the commanded, kinematic cup motion for comparison.)

Costs (Eqs. (73)-(74), (80)). Steps n = 1 .. N are N equal bins of sigma and then
``settle_steps`` equal bins of the settle time; b_n = max U_s over step n - U_0, r(n) = b_n;
terminal r(N + 1) = xi_T T with T the motion's duration and xi_T = 50. The learner's Psi(n) are
the features of theta at the bin's phase (x(1) for the settle bins).

ILC step of Algorithm 1 (Eqs. (69)-(72)), from the last trial theta_j: at the centres x_n of the
sigma bins (the last one also collecting the settle time's b),
e(x_n) = xi_nu (nu_max - sigma_dot_j(x_n)) - xi_d b(x_n),
sigma_dot_{j+1}(x_n) = kappa (sigma_dot_j(x_n) + eta e(x_n + delta x_n)),
delta x_n = -alpha_x sigma_dot_j(x_n) x_n delta_t (Eq. (72) read with a time step delta_t: the
phase change over delta_t, so the error is anticipated delta_t ahead), then theta by least
squares (Eq. (46)). The new sigma_dot is bounded below by ``ilc_nu_min`` before the fit.

Knowledge base (Fig. 32): five speed profiles extracted with the AL-DMP from demonstrations of
two similar tasks along other paths: three pick-and-place moves of a cube into a compartment
(1.8-2.3 s, one bell) and two cup placings (5.5 and 6.5 s, careful ends).

Fill level. R = 4 cm, H = 10 cm, h = 9.4 cm (6 mm freeboard; the sensor starts to read at 4 mm,
counts a spill from 5 mm): the demonstrated profile, sped up uniformly, spills below 5.0 s,
while a profile shaped along the path stays dry at 2.17 s (CMA-ES, 2 x 3000 rollouts of the same
plant; bench/liquid.py measures both). That profile is knife-edge: run 1 % slower or faster it
spills (it cancels the slosh by precise timing); the shortest profile that stays dry at +-1 %
timing takes 2.25 s (bench/liquid.py, "robust limit", 2 x 2000 candidates x 3 rollouts). The
learner (seed 1000, 8 trials of 60 rollouts, the settings under "Gains") reaches 2.38 +- 0.03 s,
no trial spilling, 7 of the 8 policies also dry at +-1 %: 1.095x the knife-edge limit, 1.05x
the robust one (Algorithm 1's own last PI2 policies: 2.39 s, none spilling, 1.103x). The
limit moves the cup at a nearly constant 0.4-0.6 m/s and starts and stops at that speed: the
path starts with a vertical lift and ends with a vertical set-down, a vertical jump does not
excite the (antisymmetric) slosh mode, and the arm executes the jump at its torque limits in
about 10 ms (6 mm lag). The joint speed limits do not bind there (max |q'| / limit 0.85);
they would below about 0.9 s.
Before the arm was simulated (the cup moving exactly as commanded, the jump an impulse) the
same search found 1.9 s.

Gains. ILC: xi_nu = 0.1, xi_d = 0.05 1/(s V), nu_max = 1 1/s, eta = 0.08, kappa = 1,
delta_t = 0.1 s, floor ilc_nu_min = 0.33 1/s. Random exploration: std 0.02 1/s per parameter,
decay 0.97 per iteration, N_b = 5, h = 10, with the diagonal shape of Sigma adapted at rate 0.4
(bound 3; :mod:`core.learning.directed`). Handover: the shortest learning trial the sensor
called dry. The knowledge-base and ILC phases are deterministic (the same in every trial and
seed), so the ILC gains were chosen on the ILC sequence itself: from the knowledge base's best
(5.4 s, careful ends), with the old floor 0.05 1/s, eta = 0.05, 0.08, 0.12 reach 2.98, 2.83,
2.95 s dry before the first ILC trial that does not lower C ends the ILC phase (eta = 0.1 ends
it at 4.2 s: its second step spills a little and C rises by 2); eta >= 0.15, or nu_max 0.5-0.8
with eta 0.2-0.5, overshoot into spills the xi_d term does not recover. Eq. (70) adds about
eta xi_nu (nu_max - nu) = 0.008 1/s per ILC step, so the careful ends of the knowledge base stay
slow; a floor on the ILC's sigma_dot starts and stops the cup at speed at once (with the arm
simulated, such a start is what the motors make of it, not an impulse). The floor also sets
the speed through the two bends between the vertical lift / set-down and the transfer (sigma
about 0.1 and 0.87), where the ILC's spills start: floor 0.30 gives ILC trials of 2.72 and
2.55 s (dry), then a spill that raises C; floors 0.32 and 0.33 give 2.63 and 2.58 s (dry), then
2.48 and 2.44 s that spill a little but still lower C (so the RL starts there), then a spill
that raises C; 0.34 spills in its first step and the RL does not recover (2.7-3.1 s).
Changing xi_nu (0.3-1), nu_max (0.5-0.7), eta (0.02-0.08) or delta_t (0.05-0.2 s) ends every
ILC phase at 2.45-2.6 s: the sensor reads nothing (below 4 mm) until a bend is about to
spill, and the ILC stops at the first step whose C does not drop.

What the random phase finds, and why the shape. The learned policies are quiet (the sensor
reads 0 V) yet +0.1 1/s on any of the weights 2-17 spills, while the first and the last two
weights (the vertical lift and set-down, which do not excite the antisymmetric slosh mode) can
rise by 0.2-0.3 1/s dry: on a 2.44 s policy those three alone give 2.32 s dry. With Sigma = std^2 I
every trial spends most of its noise on the cliff-edged middle weights, and the end weights'
share of the duration's change is lost in the rest; adapting the shape of Sigma from the PI2-
weighted moves of the N_b best trials shifts the noise onto the weights whose moves pay.
Handover: with the issue's costs b(x_n) = U_s - U_0 is continuous through U_0, so a trial that
spills by a few tenths of a volt costs no more than one just below the threshold and PI2's
policy hovers at the spill edge (Algorithm 1's own last policy is simulated beside the handed-
over one, for the record, and reported). Handing over the shortest trial the sensor called dry
(the final evaluation rollout runs it again; the simulation is deterministic) makes every
trial's result dry.
Tuning (8 trials each, seeds 0, 100, 200, 300; learned duration, mean over the 8 trials):
Sigma = std^2 I, handover policy, floor 0.32: 2.43, 2.43 s (seeds 0, 100; std 0.03-0.04,
decay 0.95, N_b 3 or 10, h 30: 2.42-2.46 s); shape rate 0.2 with floor 0.32: 2.41, 2.39 s;
floor 0.33, rate 0.2-0.6 (bound 3-5), cheapest dry trial handed over: 2.38-2.43 s, mean over
the four seeds 2.386 (rate 0.3 and 0.4), 2.389 (0.4, bound 5), 2.395 (0.6), 2.399 (0.2, h 20);
the shortest dry trial instead: 2.371 (rate 0.3 and 0.4; seeds 2.365-2.375 at 0.4, so 0.4).
Spreading xi_T T over the steps as the time each takes (r(n) = b_n + xi_T dt_n, the same C)
was worse (2.44, 2.42 s with rate 0.2, floor 0.32), so the issue's terminal xi_T T stays. A
speed basis of 10 or 12 functions spills in the first ILC step. bench/liquid.py evaluates on
seed 1000, never used for choosing settings.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from functools import lru_cache, partial
from pathlib import Path
from typing import Any

import numpy as np
from scipy.interpolate import CubicSpline

from core.errors import ExperimentError, InvalidParameter, ShapeMismatch
from core.experiments.progress import ProgressCounter
from core.experiments.registry import SeriesMap
from core.experiments.replay import check_replay_every, cup_arm_replay, replay_due
from core.learning import (
    PHASE_ILC,
    PHASE_KNOWLEDGE_BASE,
    PHASE_RANDOM,
    DirectedExplorationConfig,
    PolicySearchProblem,
    directed_exploration,
    speed_ilc_update,
    total_cost,
)
from core.sim.cup_arm import IIWA14_VELOCITY_LIMIT, ArmRun, CupArm, PathDynamics, ServoGains
from core.sim.slosh import SloshParams, simulate_slosh
from core.trajectory import ALDMP, fit_weights

__all__ = [
    "TASK_VIA_POINTS",
    "LiquidConfig",
    "LiquidTask",
    "CupTrials",
    "LiquidResult",
    "demonstration",
    "knowledge_base_demos",
    "run_liquid",
    "plot_liquid",
]

TASK_VIA_POINTS = (
    (0.72, -0.30, 0.16), (0.73, -0.29, 0.24), (0.78, -0.08, 0.31),
    (0.74, 0.20, 0.28), (0.67, 0.34, 0.20), (0.66, 0.35, 0.11),
)  # fmt: skip
"""[m] cup path of the task: on the tray, lift, over, down onto the table."""

HANDOVERS = ("policy", "best_dry", "shortest_dry")
"""What a trial hands over: Algorithm 1's last PI2 policy, its cheapest trial kept dry, or its
shortest trial kept dry (see LiquidConfig.handover)."""

HUMAN_CUP_TIMING = ((0.0, 0.35, 0.15), (0.25, 0.75, 0.70), (0.65, 1.0, 0.15))
"""Speed bumps (start, end as fractions of the duration; share of the path): careful ends."""

CUBE_TIMING = ((0.0, 0.45, 0.2), (0.25, 0.8, 0.6), (0.6, 1.0, 0.2))
"""Speed bumps of a pick-and-place move: one quick bell with short lift and drop."""


@dataclass(frozen=True)
class LiquidConfig:
    """Configuration of the liquid-transfer experiment (JSON-safe fields, all defaulted).

    Attributes:
        seed: root seed; trial s draws from SeedSequence([seed, s]).
        trials: independent learning trials (8 in the thesis).
        iterations: learning iterations per trial, one rollout each (the initial trial and
            the final evaluation come on top).
        n_best: N_b, best past trials reused by every PI2 update.
        exploration_std: std of the random exploration of theta [1/s].
        std_decay: factor on the exploration std after every random iteration.
        h: PI2 temperature sharpness.
        use_knowledge_base: start with the five knowledge-base profiles.
        use_ilc: use the ILC phase of Algorithm 1.
        demo_duration: duration of the demonstration [s].
        n_basis: AL-DMP path basis functions.
        n_speed_basis: M, speed basis functions (parameters learned).
        path_steps: sigma grid of the timing quadrature and the cup's path.
        cost_steps: N, sigma bins of the per-step cost.
        settle_steps: bins of the settle time in the per-step cost.
        settle: simulated time after arrival [s].
        dt: slosh simulation step [s].
        arm_substeps: MuJoCo arm steps per slosh step (arm step dt / arm_substeps = 1 ms).
        ik_points: samples of the joint path solved by IK (a cubic spline in sigma between).
        servo_bandwidth_hz: natural frequency of the arm's joint servos [Hz].
        radius: cup radius R [m].
        fill_height: liquid depth h [m].
        cup_height: cup inner height H [m].
        damping_ratio: zeta of the slosh mode.
        ring_width: width of the sensor's rim ring [m].
        threshold: U_0 [V].
        xi_t: xi_T, weight of the duration in the terminal cost [1/s].
        xi_nu: xi_nu of the ILC error [dimensionless].
        xi_d: xi_d of the ILC error [1/(s V)].
        nu_max: upper bound of sigma_dot in the ILC error [1/s].
        ilc_eta: ILC gain eta.
        ilc_kappa: ILC forgetting factor kappa.
        ilc_dt: ILC prediction step delta_t [s].
        ilc_nu_min: lower bound on the ILC's new sigma_dot [1/s] before the fit (Eq. (70) alone
            can drive it below zero where the error is large and the speed small; a stated
            deviation). 0.33 1/s is 0.29 m/s along the path: the ILC does not keep the
            demonstrations' careful starts and stops (module docstring, "Gains").
        profile_every: record the speed profile every this many iterations (Fig. 35).
        replay_every: add the arm's joint path, timed by the iteration's rollout, to the
            progress report of iteration 1, every k-th and the last one
            (:mod:`core.experiments.replay`; 0: never).
        shape_rate: learning rate of the diagonal shape of the exploration covariance,
            Sigma = std^2 diag(s^2) (:mod:`core.learning.directed`; 0: Sigma = std^2 I as in
            Algorithm 1; a stated deviation, module docstring "Gains").
        shape_bound: b, the shape factors s_j stay in [1/b, b].
        handover: what a trial hands over (and its final evaluation rollout runs): "policy",
            Algorithm 1's last PI2 policy theta_{I+1}; "best_dry", the learning trial with the
            lowest total cost C among those whose sensor never read over U_0; "shortest_dry",
            the shortest such trial. The simulation is deterministic, so a dry trial run again
            is dry again; with "policy" nothing guarantees that.
    """

    seed: int = 0
    trials: int = 8
    iterations: int = 58
    n_best: int = 5
    exploration_std: float = 0.02
    std_decay: float = 0.97
    h: float = 10.0
    use_knowledge_base: bool = True
    use_ilc: bool = True
    demo_duration: float = 10.0
    n_basis: int = 30
    n_speed_basis: int = 20
    path_steps: int = 2000
    cost_steps: int = 100
    settle_steps: int = 20
    settle: float = 1.0
    dt: float = 0.005
    arm_substeps: int = 5
    ik_points: int = 201
    servo_bandwidth_hz: float = 10.0
    radius: float = 0.04
    fill_height: float = 0.094
    cup_height: float = 0.10
    damping_ratio: float = 0.01
    ring_width: float = 0.002
    threshold: float = 4.5
    xi_t: float = 50.0
    xi_nu: float = 0.1
    xi_d: float = 0.05
    nu_max: float = 1.0
    ilc_eta: float = 0.08
    ilc_kappa: float = 1.0
    ilc_dt: float = 0.1
    ilc_nu_min: float = 0.33
    profile_every: int = 10
    replay_every: int = 0
    shape_rate: float = 0.4
    shape_bound: float = 3.0
    handover: str = "shortest_dry"

    def __post_init__(self) -> None:
        for name in ("trials", "iterations", "n_best", "n_basis", "n_speed_basis",
                     "cost_steps", "settle_steps", "profile_every", "arm_substeps"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise InvalidParameter(f"{name} must be an integer >= 1, got "
                                       f"{getattr(self, name)!r}")
        if self.path_steps < 10 * self.cost_steps:
            raise InvalidParameter(f"path_steps must be >= 10 cost_steps = "
                                   f"{10 * self.cost_steps}, got {self.path_steps}")
        for name in ("demo_duration", "settle", "dt", "xi_t", "nu_max"):
            if not getattr(self, name) > 0:
                raise InvalidParameter(f"{name} must be > 0, got {getattr(self, name)}")
        if not self.dt <= 0.02:
            raise InvalidParameter(f"dt must be <= 0.02 s (slosh period ~0.3 s), got {self.dt}")
        check_replay_every(self.replay_every)
        if self.handover not in HANDOVERS:
            raise InvalidParameter(f"handover must be one of {HANDOVERS}, got {self.handover!r}")
        if not isinstance(self.ik_points, int) or self.ik_points < 20:
            raise InvalidParameter(f"ik_points must be an integer >= 20, got {self.ik_points!r}")
        if not self.exploration_std >= 0:
            raise InvalidParameter(f"exploration_std must be >= 0, got {self.exploration_std}")
        self.slosh()  # checks the cup

    def slosh(self) -> SloshParams:
        """The cup and its sensor."""
        return SloshParams(self.radius, self.fill_height, self.cup_height, self.damping_ratio,
                           ring_width=self.ring_width, threshold=self.threshold)

    def learner_config(self) -> DirectedExplorationConfig:
        """Algorithm 1's parameters (one rollout per iteration, no extra policy rollouts)."""
        return DirectedExplorationConfig(
            iterations=self.iterations, n_best=self.n_best,
            exploration_std=self.exploration_std, std_decay=self.std_decay,
            rollouts_per_iteration=1, h=self.h, evaluate_policy=False,
            shape_rate=self.shape_rate, shape_bound=self.shape_bound)


# ----------------------------------------------------------------- demonstrations
def _spline_path(via: np.ndarray, n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """Arc length (n,) [m] and points (n, 3) of a natural cubic spline through via points."""
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(via, axis=0), axis=1))])
    p = CubicSpline(chord / chord[-1], via, bc_type="natural")(np.linspace(0.0, 1.0, n))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    return s, p


def _bump_speed(t: np.ndarray, duration: float,
                bumps: tuple[tuple[float, float, float], ...]) -> np.ndarray:
    """Sum of sin^2 bumps (start, end fractions of the duration, area share), (T,) [1/s]."""
    v = np.zeros_like(t)
    for a, b, area in bumps:
        t0, w = a * duration, (b - a) * duration
        inside = (t >= t0) & (t <= t0 + w)
        v[inside] += 2.0 * area / w * np.sin(np.pi * (t[inside] - t0) / w) ** 2
    return v


def demonstration(via: np.ndarray, duration: float,
                  bumps: tuple[tuple[float, float, float], ...] = HUMAN_CUP_TIMING,
                  fps: float = 100.0) -> tuple[np.ndarray, np.ndarray]:
    """A recorded move along a smooth path through via points with a human-like timing.

    Args:
        via: (P, 3) via points [m].
        duration: [s].
        bumps: speed bumps (start, end as fractions of the duration; share of the path).
        fps: sample rate [Hz].

    Returns:
        t (T,) [s] and positions (T, 3) [m], at rest at both ends.

    Raises:
        InvalidParameter: duration or fps not > 0, or fewer than two via points.
    """
    via = np.asarray(via, float)
    if via.ndim != 2 or via.shape[0] < 2 or via.shape[1] != 3:
        raise InvalidParameter(f"via must be (P >= 2, 3), got {via.shape}")
    if not (duration > 0 and fps > 0):
        raise InvalidParameter(f"duration and fps must be > 0, got {duration}, {fps}")
    s, p = _spline_path(via)
    t = np.arange(int(round(duration * fps)) + 1) / fps
    v = _bump_speed(t, duration, bumps)
    progress = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    progress *= s[-1] / progress[-1]
    return t, np.stack([np.interp(progress, s, p[:, d]) for d in range(3)], -1)


def knowledge_base_demos() -> list[tuple[np.ndarray, np.ndarray]]:
    """Demonstrations of the two similar tasks (Fig. 32): 3 cube placings, 2 cup placings.

    Returns:
        Five (t (T,), positions (T, 3)) recordings, along paths other than the task's.
    """
    cube = ((0.60, 0.10, 0.12), (0.61, 0.08, 0.22), (0.70, -0.05, 0.26), (0.76, -0.15, 0.20),
            (0.76, -0.16, 0.14))
    cup = ((0.70, 0.30, 0.12), (0.70, 0.29, 0.20), (0.76, 0.05, 0.27), (0.72, -0.20, 0.22),
           (0.70, -0.25, 0.13))
    out = []
    for k, duration in enumerate((1.8, 2.0, 2.3)):
        via = np.asarray(cube) + np.array([0.0, 0.03 * k, 0.01 * k])
        out.append(demonstration(via, duration, CUBE_TIMING))
    for k, duration in enumerate((5.5, 6.5)):
        via = np.asarray(cup) + np.array([0.02 * k, 0.0, 0.0])
        out.append(demonstration(via, duration, HUMAN_CUP_TIMING))
    return out


# ----------------------------------------------------------------- the task
@dataclass(frozen=True)
class CupTrials:
    """What K simulated transfers did.

    Attributes:
        duration: (K,) time to reach the end of the path [s].
        step_voltage: (K, N + S) max U_s per cost step (sigma bins, then settle bins) [V].
        max_voltage: (K,) max U_s over the whole trial [V].
        max_wall: (K,) highest surface elevation at the wall [m].
        spilled: (K,) max U_s > U_0.
        steps: MuJoCo arm steps simulated, summed over K (the slosh takes one step per
            ``arm_substeps`` of them).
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
    steps: int
    velocity_ratio: np.ndarray
    torque_ratio: np.ndarray
    tracking_error: np.ndarray
    max_tilt: np.ndarray
    stopped: np.ndarray


@dataclass(frozen=True)
class LiquidTask:
    """The task as functions of theta: timing, cup motion, slosh, costs, the ILC step.

    Attributes:
        config: the experiment configuration.
        dmp: the AL-DMP of the demonstration.
        demo_t: (T,) demonstration time [s].
        demo_y: (T, 3) demonstrated cup path [m].
        sigma: (J + 1,) sigma grid of the path.
        path: (J + 1, 3) AL-DMP path y(sigma) [m].
        tangent: (J + 1, 3) dy/dsigma [m].
        knowledge_base: five theta (1, M) from the knowledge-base demonstrations.
        arm: the arm (MuJoCo plant, pinocchio IK).
        joints: (J + 1, 7) joint path q(sigma) carrying the cup upright along ``path`` [rad].
        joints_ds: (J + 1, 7) dq/dsigma [rad].
        dynamics: the inverse-dynamics terms along the joint path.
    """

    config: LiquidConfig
    dmp: ALDMP = field(init=False)
    demo_t: np.ndarray = field(init=False)
    demo_y: np.ndarray = field(init=False)
    sigma: np.ndarray = field(init=False)
    path: np.ndarray = field(init=False)
    tangent: np.ndarray = field(init=False)
    knowledge_base: tuple[np.ndarray, ...] = field(init=False)
    arm: CupArm = field(init=False)
    joints: np.ndarray = field(init=False)
    joints_ds: np.ndarray = field(init=False)
    dynamics: PathDynamics = field(init=False)

    def __post_init__(self) -> None:
        c = self.config
        t, y = demonstration(np.asarray(TASK_VIA_POINTS), c.demo_duration)
        dmp = ALDMP.fit(t, y, c.n_basis, n_speed_basis=c.n_speed_basis)
        sigma = np.linspace(0.0, 1.0, c.path_steps + 1)
        path = dmp.path(c.path_steps + 1)[0]
        set_ = object.__setattr__
        set_(self, "dmp", dmp)
        set_(self, "demo_t", t)
        set_(self, "demo_y", y)
        set_(self, "sigma", sigma)
        set_(self, "path", path)
        set_(self, "tangent", np.gradient(path, sigma, axis=0))
        kb = [ALDMP.fit(tk, yk, c.n_basis, n_speed_basis=c.n_speed_basis).speed_weights
              for tk, yk in knowledge_base_demos()]
        set_(self, "knowledge_base", tuple(self.theta_from_v(v) for v in kb))
        arm = CupArm(ServoGains(c.servo_bandwidth_hz))
        spline = self._joint_spline(arm, sigma, path)
        q, dq, ddq = spline(sigma), spline(sigma, 1), spline(sigma, 2)
        set_(self, "arm", arm)
        set_(self, "joints", q)
        set_(self, "joints_ds", dq)
        set_(self, "dynamics", arm.path_dynamics(q, dq, ddq))

    def _joint_spline(self, arm: CupArm, sigma: np.ndarray, path: np.ndarray) -> CubicSpline:
        """q(sigma): IK at ``ik_points`` samples of the path, a cubic spline in sigma between."""
        idx = np.linspace(0, sigma.size - 1, self.config.ik_points).round().astype(int)
        res = arm.ik(path[idx], iterations=200, damping=1e-8, tol=1e-20)
        if res.position_error.max() > 1e-5:
            raise ExperimentError(f"IK misses the cup path by {res.position_error.max():.2e} m")
        return CubicSpline(sigma[idx], res.q)

    # ------------------------------------------------------------ parameterisation
    @property
    def centers(self) -> np.ndarray:
        """(M,) centres c_j of the speed basis (theta_j = v_j c_j)."""
        return self.dmp.speed_basis.centers

    def theta_from_v(self, v: np.ndarray) -> np.ndarray:
        """Policy theta (1, M) of AL-DMP speed weights v (M,)."""
        return (np.asarray(v, float) * self.centers)[None]

    def features(self, x: np.ndarray) -> np.ndarray:
        """(..., M) d sigma_dot / d theta at phases x: psi_j x / (c_j sum psi)."""
        x = np.asarray(x, float)
        return self.dmp.speed_basis.normalized(x) * (x[..., None] / self.centers)

    def sigma_dot(self, thetas: np.ndarray, x: np.ndarray, scale: float = 1.0) -> np.ndarray:
        """Clamped speed profile scale * max(sigma_dot(x), floor) (K, ...) [1/s], Eq. (45)."""
        th = _check_thetas(thetas, self.config.n_speed_basis)
        raw = 1.0 + np.einsum("...m,km->k...", self.features(x), th[:, 0])
        return scale * np.maximum(raw, self.dmp.speed_floor)

    @property
    def theta0(self) -> np.ndarray:
        """(1, M) the demonstration's own speed profile, theta_1."""
        return self.theta_from_v(self.dmp.speed_weights)

    @property
    def step_phases(self) -> np.ndarray:
        """(N + S,) phase of each cost step: sigma-bin centres, then x(1) for the settle bins."""
        c = self.config
        centres = (np.arange(c.cost_steps) + 0.5) / c.cost_steps
        x = np.exp(-self.dmp.gains.alpha_x * centres)
        end = np.exp(-self.dmp.gains.alpha_x)
        return np.concatenate([x, np.full(c.settle_steps, end)])

    @property
    def psi(self) -> np.ndarray:
        """(N + S, M) the learner's activations: the features of theta at the steps' phases."""
        return self.features(self.step_phases)

    # ------------------------------------------------------------ simulation
    def timing(self, thetas: np.ndarray, scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """t(sigma) (K, J + 1) [s] by the trapezoidal rule on 1/sigma_dot, and sigma_dot."""
        x = np.exp(-self.dmp.gains.alpha_x * self.sigma)
        rate = self.sigma_dot(thetas, x, scale)
        dt = 0.5 * (1.0 / rate[:, 1:] + 1.0 / rate[:, :-1]) * np.diff(self.sigma)
        return np.concatenate([np.zeros((len(rate), 1)), np.cumsum(dt, axis=1)], 1), rate

    def cup_motion(self, thetas: np.ndarray, scale: float = 1.0) -> dict[str, np.ndarray]:
        """The cup on the time grid t_k = k dt, k = 0 .. n - 1 (rest before and after).

        Returns:
            "t" (n,), "sigma" (K, n) (1 after arrival), "velocity" (K, n, 3) [m/s],
            "accel" (K, n, 3) [m/s^2] held over [t_k - dt, t_k) (first entry: from rest at
            t = -dt), "duration" (K,) [s].
        """
        c = self.config
        tn, rate = self.timing(thetas, scale)
        duration = tn[:, -1]
        t = np.arange(int(np.ceil((duration.max() + c.settle) / c.dt)) + 1) * c.dt
        k = len(tn)
        sig, vel = np.ones((k, t.size)), np.zeros((k, t.size, 3))
        for i in range(k):
            moving = t <= duration[i]
            s = np.interp(t[moving], tn[i], self.sigma)
            sig[i, moving] = s
            r = np.interp(s, self.sigma, rate[i])
            tan = np.stack([np.interp(s, self.sigma, self.tangent[:, d]) for d in range(3)], -1)
            vel[i, moving] = tan * r[:, None]
        accel = np.diff(vel, axis=1, prepend=0.0) / c.dt
        return {"t": t, "sigma": sig, "velocity": vel, "accel": accel, "duration": duration}

    def arm_reference(self, thetas: np.ndarray, scale: float = 1.0) -> dict[str, np.ndarray]:
        """The commanded joint motion on the arm's time grid (what the servos are given).

        Arm step i (i = 0 .. n S - 1, S = ``arm_substeps``, h = dt / S) ends at
        tau_i = (i + 1) h - dt, so the S steps of slosh step k end at t_k (the cup rests
        before t = 0 and after arrival, as in :meth:`cup_motion`).

        Returns:
            "q" (K, n S, 7) [rad], "qd" (K, n S, 7) [rad/s], "tau_ff" (K, n S, 7) [N m], the
            commanded "cup" position (K, n S, 3) [m], the "gravity" torques there (K, n S, 7)
            [N m], "duration" (K,) [s], "t_sigma" (K, J + 1) the time t(sigma) [s].
        """
        c = self.config
        tn, rate = self.timing(thetas, scale)
        duration = tn[:, -1]
        n = int(np.ceil((duration.max() + c.settle) / c.dt)) + 1
        h = c.dt / c.arm_substeps
        tau = (np.arange(n * c.arm_substeps) + 1) * h - c.dt
        sig = np.empty((len(tn), tau.size))
        sd = np.zeros_like(sig)
        for i in range(len(tn)):
            sig[i] = np.interp(tau, tn[i], self.sigma)  # 0 before the start, 1 after arrival
            moving = (tau >= 0) & (tau <= duration[i])
            sd[i, moving] = np.interp(sig[i, moving], self.sigma, rate[i])
        sdd = np.diff(sd, axis=1, prepend=0.0) / h
        j, w = self._grid_weights(sig)
        at = lambda a: a[j] * (1.0 - w) + a[j + 1] * w  # noqa: E731 (linear in sigma)
        d = self.dynamics
        tau_ff = at(d.a) * sdd[..., None] + at(d.b) * sd[..., None] ** 2 \
            + at(d.d) * sd[..., None] + at(d.g)
        return {"q": at(self.joints), "qd": at(self.joints_ds) * sd[..., None], "tau_ff": tau_ff,
                "cup": at(self.path), "gravity": at(d.g), "duration": duration, "t_sigma": tn}

    def _grid_weights(self, sig: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Left sample index and weight of sigma values on the uniform sigma grid."""
        x = np.clip(sig, 0.0, 1.0) * (self.sigma.size - 1)
        j = np.minimum(x.astype(int), self.sigma.size - 2)
        return j, (x - j)[..., None]

    def simulate(self, thetas: np.ndarray, scale: float = 1.0) -> CupTrials:
        """Run K transfers: the arm executes the motion, the liquid feels the cup's accelerometer.

        The commanded joint motion (:meth:`arm_reference`) goes to the arm's torque-limited
        servos (:meth:`CupArm.execute`, MuJoCo); the cup's specific force, averaged over each
        slosh step, drives the slosh model (:func:`simulate_slosh`, g_eff = -(a - g) in the
        cup's frame); the spill sensor reads its wall height.

        Args:
            thetas: (K, 1, M) policies.
            scale: uniform speed-up factor on sigma_dot (1: as parameterised).

        Returns:
            Durations, per-step sensor peaks, spill flags, what the arm did.
        """
        c = self.config
        ref = self.arm_reference(thetas, scale)
        run, stop = self._execute(ref)
        k, steps = run.specific_force.shape[:2]
        force = run.specific_force.reshape(k, steps // c.arm_substeps, c.arm_substeps, 3)
        accel = force.mean(axis=2)
        params = c.slosh()
        accel[..., 2] -= params.gravity  # simulate_slosh's g_eff = -accel - g e_z = -(a - g)
        trace = simulate_slosh(accel, c.dt, params)
        u = trace.voltage[:, 1:]  # the state after each held acceleration
        t = np.arange(u.shape[1]) * c.dt
        sigma = np.array([np.interp(t, tn, self.sigma) for tn in ref["t_sigma"]])
        step = self._step_index(t, sigma, ref["duration"])
        per_step = np.zeros((len(u), c.cost_steps + c.settle_steps))
        for i in range(len(u)):
            stopped = np.arange(u.shape[1]) * c.arm_substeps >= stop[i]
            u[i, stopped] = params.u_max  # an aborted transfer is a failed one (see _execute)
            np.maximum.at(per_step[i], step[i], u[i])
        peak = u.max(axis=1)
        track = np.linalg.norm(run.cup_position[:, 1:] - ref["cup"][:, :-1], axis=2)
        track[np.arange(track.shape[1])[None] >= stop[:, None]] = 0.0
        return CupTrials(ref["duration"], per_step, peak, trace.wall.max(axis=1),
                         peak > params.threshold, int(k * steps + np.sum(stop < steps) * steps),
                         run.velocity_ratio, run.torque_ratio, track.max(axis=1),
                         run.tilt.max(axis=1), stop < steps)

    def _execute(self, ref: dict[str, np.ndarray]) -> tuple[ArmRun, np.ndarray]:
        """The arm runs the reference; a joint over its velocity limit triggers a safety stop.

        The iiwa monitors its axis speeds and stops when one exceeds its limit; here the
        servos then hold the commanded pose of that instant (q'_ref = 0, gravity feed-forward)
        with whatever torque they have, i.e. the arm brakes as hard as its motors allow, and
        the rollout is simulated again with that reference from the start (the same motion up
        to the stop). The cup never arrives, so :meth:`simulate` counts the trial as failed
        (the sensor read as U_max from the stop on); the braking alone spills too.

        Returns:
            The executed motions and, per rollout (K,), the arm step of the safety stop
            (the number of steps if none).
        """
        run = self.arm.execute(ref["q"], ref["qd"], ref["tau_ff"], self.joints[0])
        over = np.any(np.abs(run.qd) > IIWA14_VELOCITY_LIMIT, axis=2)
        steps = over.shape[1]
        stop = np.where(over.any(axis=1), np.argmax(over, axis=1) + 1, steps)
        hit = np.flatnonzero(stop < steps)
        if hit.size == 0:
            return run, stop
        q, qd, tau = (ref[key][hit].copy() for key in ("q", "qd", "tau_ff"))
        for j, i in enumerate(stop[hit]):
            q[j, i:], qd[j, i:], tau[j, i:] = q[j, i], 0.0, ref["gravity"][hit[j], i]
        again = self.arm.execute(q, qd, tau, self.joints[0])
        fields = {}
        for name in ("q", "qd", "torque", "specific_force", "cup_position", "cup_axis"):
            a = getattr(run, name).copy()
            a[hit] = getattr(again, name)
            fields[name] = a
        return ArmRun(**fields), stop

    def _step_index(self, t: np.ndarray, sigma: np.ndarray, duration: np.ndarray) -> np.ndarray:
        """Cost step of every time sample (K, n): sigma bin while moving, then settle bin."""
        c = self.config
        moving = np.minimum((sigma * c.cost_steps).astype(int), c.cost_steps - 1)
        after = (t[None] - duration[:, None]) / c.settle * c.settle_steps
        settle = c.cost_steps + np.clip(after.astype(int), 0, c.settle_steps - 1)
        return np.where(t[None] <= duration[:, None], moving, settle)

    def costs(self, thetas: np.ndarray) -> np.ndarray:
        """Per-step costs (K, N + S + 1) of running thetas (:meth:`step_costs`)."""
        return self.step_costs(self.simulate(thetas))

    def step_costs(self, trials: CupTrials) -> np.ndarray:
        """Per-step costs (K, N + S + 1): r(n) = max U_s - U_0 per step, r(N+1) = xi_T T."""
        b = trials.step_voltage - self.config.threshold
        return np.concatenate([b, self.config.xi_t * trials.duration[:, None]], 1)

    def ilc_step(self, theta: np.ndarray) -> np.ndarray:
        """The ILC step of Algorithm 1 after running theta (1, M) once more (see below)."""
        return self.ilc_from_sensor(theta, self.simulate(theta[None]).step_voltage[0])

    def ilc_from_sensor(self, theta: np.ndarray, step_voltage: np.ndarray) -> np.ndarray:
        """The ILC step of Algorithm 1, Eqs. (69)-(72) (see the module docstring).

        Args:
            theta: (1, M) policy of the last trial.
            step_voltage: (N + S,) its max U_s per cost step [V].

        Returns:
            (1, M) policy of the next trial.
        """
        c = self.config
        b = np.asarray(step_voltage, float) - c.threshold
        b_bins = b[: c.cost_steps].copy()
        b_bins[-1] = max(b_bins[-1], b[c.cost_steps:].max())
        x = self.step_phases[: c.cost_steps]
        nu = self.sigma_dot(theta[None], x)[0]
        e = c.xi_nu * (c.nu_max - nu) - c.xi_d * b_bins
        new = speed_ilc_update(x, nu, e, self.dmp.gains.alpha_x, 1.0, c.ilc_dt,
                               c.ilc_kappa, c.ilc_eta)
        new = np.maximum(new, c.ilc_nu_min)
        return fit_weights(self.features(x), (new - 1.0)[:, None])[0][None]

    def problem(self) -> PolicySearchProblem:
        """The task as a learner sees it: theta_1 (the demonstration), Psi, the costs."""
        return PolicySearchProblem(theta0=self.theta0, psi=self.psi, rollout=self.costs)

    def profile(self, theta: np.ndarray, n: int = 101) -> np.ndarray:
        """Speed of the cup |dy/dt| [m/s] at sigma = k / (n - 1) for theta (1, M) (Fig. 35)."""
        sigma = np.linspace(0.0, 1.0, n)
        x = np.exp(-self.dmp.gains.alpha_x * sigma)
        speed = np.linalg.norm(self.tangent, axis=1)
        return np.interp(sigma, self.sigma, speed) * self.sigma_dot(theta[None], x)[0]

    def arm_path(self, n: int = 200) -> tuple[np.ndarray, np.ndarray]:
        """Joint path (n, 7) [rad] carrying the cup along the AL-DMP path, and its IK error [m]."""
        idx = np.linspace(0, self.sigma.size - 1, n).round().astype(int)
        res = self.arm.ik(self.path[idx])
        return res.q, res.position_error


def _check_thetas(thetas: np.ndarray, m: int) -> np.ndarray:
    th = np.asarray(thetas, float)
    if th.ndim != 3 or th.shape[1:] != (1, m):
        raise ShapeMismatch(f"thetas must be (K, 1, {m}), got {th.shape}")
    return th


def uniform_speedup_limit(task: LiquidTask, theta: np.ndarray | None = None, *,
                          tol: float = 1e-3) -> float:
    """Shortest duration [s] of a profile sped up uniformly (sigma_dot x c) without a spill.

    Bisection on the factor c (the spill is monotone in c in practice, not by proof).

    Args:
        task: the task.
        theta: (1, M) profile to speed up (default the demonstration's).
        tol: relative tolerance on c.

    Raises:
        ExperimentError: the profile spills even at its own speed.
    """
    theta = task.theta0 if theta is None else theta
    if task.simulate(theta[None]).spilled[0]:
        raise ExperimentError("the profile spills at its own speed; no uniform speed-up is dry")
    lo, hi = 1.0, 2.0
    while not task.simulate(theta[None], hi).spilled[0]:
        lo, hi = hi, 2.0 * hi
    while hi - lo > tol * lo:
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if task.simulate(theta[None], mid).spilled[0] else (mid, hi)
    return float(task.simulate(theta[None], lo).duration[0])


# ----------------------------------------------------------------- running it
@dataclass(frozen=True)
class LiquidResult:
    """Everything one run of the experiment produced (S trials, I iterations).

    Attributes:
        config: the configuration that ran.
        phase: (S, I) strategy per iteration (0 knowledge base, 1 ILC, 2 random).
        cost: (S, I) total cost C of each iteration's rollout.
        best_cost: (S, I) lowest C of any rollout so far.
        duration: (S, I) duration of each iteration's rollout [s].
        spilled: (S, I) whether it spilled.
        initial_duration: duration of the demonstration's profile theta_1 [s].
        initial_cost: its total cost.
        final_duration: (S,) duration of the learned policy [s].
        final_spilled: (S,) whether the learned policy spills.
        final_cost: (S,) its total cost.
        best_dry_duration: (S,) shortest rollout without a spill in each trial [s].
        policy_duration: (S,) duration of Algorithm 1's own last policy theta_{I+1} [s] (the
            handed-over one with ``handover="policy"``; otherwise simulated for the record,
            not a learning rollout).
        policy_spilled: (S,) whether that policy spills.
        rollouts: (S,) rollouts per trial (initial + iterations + final evaluation).
        profile_sigma: (P,) sigma at which profiles are sampled.
        profile_iterations: iterations whose rollout's profile is kept (0: theta_1).
        profiles: (S, len(profile_iterations), P) cup speed [m/s] of those rollouts.
        final_profile: (S, P) cup speed of the learned policy [m/s].
        final_theta: (S, 1, M) the learned policies.
        knowledge_base_durations: (5,) durations of the knowledge-base profiles [s].
        ik_error_max: largest IK position error along the path [m].
        sim_steps: MuJoCo arm steps simulated (1 ms each; the slosh takes one per arm_substeps).
        cancelled: True if ``should_stop`` ended the run early (whole trials are kept).
        wall_s: wall time [s].
    """

    config: LiquidConfig
    phase: np.ndarray
    cost: np.ndarray
    best_cost: np.ndarray
    duration: np.ndarray
    spilled: np.ndarray
    initial_duration: float
    initial_cost: float
    final_duration: np.ndarray
    final_spilled: np.ndarray
    final_cost: np.ndarray
    best_dry_duration: np.ndarray
    policy_duration: np.ndarray
    policy_spilled: np.ndarray
    rollouts: np.ndarray
    profile_sigma: np.ndarray
    profile_iterations: tuple[int, ...]
    profiles: np.ndarray
    final_profile: np.ndarray
    final_theta: np.ndarray
    knowledge_base_durations: np.ndarray
    ik_error_max: float
    sim_steps: int
    cancelled: bool
    wall_s: float

    @property
    def switch_iteration(self) -> np.ndarray:
        """(S,) first iteration (1-based) with random exploration (I + 1 if none)."""
        hit = self.phase == PHASE_RANDOM
        return np.where(hit.any(axis=1), np.argmax(hit, axis=1) + 1, self.phase.shape[1] + 1)

    def summary(self) -> dict[str, Any]:
        """Headline figures: learned duration, ratio to the demonstration, spills."""
        learned = float(np.mean(self.final_duration)) if self.final_duration.size else None
        return {
            "trials": int(self.final_duration.size),
            "demo_duration_s": self.initial_duration,
            "learned_duration_s": learned,
            "learned_duration_std_s": float(np.std(self.final_duration))
            if self.final_duration.size else None,
            "ratio": learned / self.initial_duration if learned is not None else None,
            "spilled_trials": int(np.sum(self.final_spilled)),
            "best_dry_duration_s": float(np.mean(self.best_dry_duration))
            if self.best_dry_duration.size else None,
            "handover": self.config.handover,
            "policy_duration_s": float(np.mean(self.policy_duration))
            if self.policy_duration.size else None,
            "policy_spilled_trials": int(np.sum(self.policy_spilled)),
            "rollouts": int(np.max(self.rollouts)) if self.rollouts.size else 0,
            "switch_iteration_mean": float(np.mean(self.switch_iteration))
            if self.phase.size else None,
            "sim_steps": self.sim_steps,
            "wall_s": self.wall_s,
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (arrays as lists), with the Fig. 35 profiles per iteration."""
        return {
            "config": asdict(self.config),
            "summary": self.summary(),
            "phase": self.phase.tolist(),
            "cost": self.cost.tolist(),
            "best_cost": self.best_cost.tolist(),
            "duration": self.duration.tolist(),
            "spilled": self.spilled.tolist(),
            "initial_duration": self.initial_duration,
            "initial_cost": self.initial_cost,
            "final_duration": self.final_duration.tolist(),
            "final_spilled": self.final_spilled.tolist(),
            "final_cost": self.final_cost.tolist(),
            "best_dry_duration": self.best_dry_duration.tolist(),
            "policy_duration": self.policy_duration.tolist(),
            "policy_spilled": self.policy_spilled.tolist(),
            "rollouts": self.rollouts.tolist(),
            "switch_iteration": self.switch_iteration.tolist(),
            "profile_sigma": self.profile_sigma.tolist(),
            "profile_iterations": list(self.profile_iterations),
            "profiles": self.profiles.tolist(),
            "final_profile": self.final_profile.tolist(),
            "final_theta": self.final_theta.tolist(),
            "knowledge_base_durations": self.knowledge_base_durations.tolist(),
            "ik_error_max": self.ik_error_max,
            "sim_steps": self.sim_steps,
            "cancelled": self.cancelled,
            "wall_s": self.wall_s,
        }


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
        if replay_due(c.replay_every, i, c.iterations):
            t_sigma, _ = task.timing(rec.thetas[-1][None])
            metrics["replay"] = cup_arm_replay(t_sigma[0], task.sigma, task.joints).to_dict()
        emit(metrics)

    res = directed_exploration(
        problem, c.learner_config(), rng,
        knowledge_base=task.knowledge_base if c.use_knowledge_base else (),
        ilc_step=rec.ilc_step if c.use_ilc else None,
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
        if len(run["rows"]) < config.iterations:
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

    its = tuple(range(0, c.iterations + 1, c.profile_every))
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
        sim_steps=int(sum(r["steps"] for r in runs)), cancelled=cancelled, wall_s=wall)


# ----------------------------------------------------------------- plots
def plot_liquid(result: LiquidResult, out_dir: Path) -> list[Path]:
    """Fig. 34 (cost, phases marked), Fig. 35 (speed over sigma), durations (PNG, Agg).

    Args:
        result: a finished run.
        out_dir: folder for the PNGs (created if missing).

    Returns:
        Paths of liquid_cost.png, liquid_speed.png, liquid_duration.png.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / n for n in ("liquid_cost.png", "liquid_speed.png", "liquid_duration.png")]
    _plot_cost(result, paths[0], plt)
    _plot_speed(result, paths[1], plt)
    _plot_duration(result, paths[2], plt)
    return paths


def _mark_phases(ax: Any, result: LiquidResult) -> None:
    n_kb = int(np.sum(result.phase[0] == PHASE_KNOWLEDGE_BASE))
    switch = float(np.mean(result.switch_iteration))
    if n_kb:
        ax.axvline(n_kb + 0.5, ls="--", color="k", lw=1)
    if np.any(result.phase == PHASE_ILC):
        ax.axvline(switch - 0.5, ls="--", color="k", lw=1)
    top = ax.get_ylim()[1]
    for x, label in ((max(n_kb, 1) / 2 + 0.5, "KB"), ((n_kb + switch) / 2, "ILC"),
                     ((switch + result.phase.shape[1]) / 2, "RL")):
        ax.text(x, top, label, ha="center", va="top", fontsize=9)


def _plot_cost(result: LiquidResult, path: Path, plt: Any) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.2))
    it = np.arange(1, result.cost.shape[1] + 1)
    for key, label in (("cost", "rollout cost"), ("best_cost", "best so far")):
        v = getattr(result, key)
        m, s = v.mean(axis=0), v.std(axis=0)
        line = ax.plot(it, m, label=f"{label} (mean)")[0]
        ax.fill_between(it, m - s, m + s, color=line.get_color(), alpha=0.2)
    ax.axhline(result.initial_cost, ls=":", color="0.4", lw=1, label="demonstration")
    ax.set_xlabel("iteration")
    ax.set_ylabel("cost C")
    ax.set_title(f"Fig. 34: mean +- std over {result.cost.shape[0]} learning trials")
    ax.legend(fontsize=8, loc="center right")
    _mark_phases(ax, result)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_speed(result: LiquidResult, path: Path, plt: Any) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.2))
    colors = plt.cm.viridis(np.linspace(0.0, 0.9, len(result.profile_iterations)))
    for k, (i, col) in enumerate(zip(result.profile_iterations, colors, strict=True)):
        label = "demonstration (iteration 0)" if i == 0 else f"iteration {i}"
        ax.plot(result.profile_sigma, result.profiles[0, k], color=col, label=label)
    ax.plot(result.profile_sigma, result.final_profile[0], "r-", lw=2,
            label=f"learned ({result.final_duration[0]:.2f} s)")
    ax.set_xlabel("normalised arc length sigma")
    ax.set_ylabel("cup speed [m/s]")
    ax.set_title("Fig. 35: speed profile over the path (trial 1)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_duration(result: LiquidResult, path: Path, plt: Any) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.2))
    it = np.arange(1, result.duration.shape[1] + 1)
    for s in range(result.duration.shape[0]):
        ax.plot(it, result.duration[s], "-", color="0.7", lw=0.8)
        wet = result.spilled[s]
        ax.plot(it[wet], result.duration[s, wet], "x", color="tab:red", ms=4)
    ax.plot(it, result.duration.mean(axis=0), "k-", lw=1.5, label="mean")
    ax.plot([], [], "x", color="tab:red", label="spilled")
    ax.axhline(result.initial_duration, ls=":", color="0.4", label="demonstration")
    ax.set_yscale("log")
    ax.set_xlabel("iteration")
    ax.set_ylabel("duration of the rollout [s]")
    ax.legend(fontsize=8)
    _mark_phases(ax, result)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
