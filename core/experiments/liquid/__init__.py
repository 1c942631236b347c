"""Liquid transfer (thesis Sec. 4.4): learn the fastest speed profile that spills nothing.

The robot (:mod:`core.sim.cup_arm`, a 7-DOF arm of the LWR / iiwa class) carries a full cup from
a tray to the table along a demonstrated path. The path is fixed; only the speed is learned.

- :mod:`.demonstration`: the built-in kinaesthetic demonstration, a smooth path through via
  points (lift off the tray, over, down onto the table; 0.88 m) timed like a careful person
  over ``policy.demo_duration`` (10 s): slow lift, faster transfer, slow set-down; and the
  knowledge base (Fig. 32), five profiles of two similar tasks along other paths.
- :mod:`.recorded`: a person's demonstration instead (``demonstration: {recording, start,
  end}``): the segment's hand path, smoothed, its still ends cut, placed on the tray and
  scaled into the arm's reach by a stated rule (``hand_path``); its duration is the
  demonstration's. :func:`check_demonstration` refuses, before a run is queued, a segment the
  run could not use, naming the first point the arm cannot reach with the cup upright.
- :mod:`.policy`: the demonstration's AL-DMP (:class:`core.trajectory.ALDMP`) and the policy
  theta, its rescaled speed weights: sigma_dot(x) = 1 + sum_j theta_j psi_j(x) x / (c_j sum psi)
  (Eq. (45)), t(sigma) by quadrature.
- :mod:`.plant`: a rollout. The commanded joint motion along the path (IK by pinocchio, the
  cup upright) is executed by the arm in MuJoCo under torque-limited servos, with a safety stop
  over the iiwa's joint velocity limits; the cup's accelerometer drives the slosh pendulum
  (:mod:`core.sim.slosh`), read by the spill sensor as U_s(t).
- :mod:`.costs`: r(n) = max U_s over step n - U_0 over N sigma bins and the settle bins,
  terminal r(N + 1) = xi_T T (Eqs. (73)-(74), (80)).
- :mod:`.ilc`: the ILC step of Algorithm 1 on sigma_dot (Eqs. (69)-(72)).
- :mod:`.task`: :class:`LiquidTask`, the parts together as functions of theta.
- :mod:`.run`: :func:`run_liquid`, ``trials`` learning trials of Algorithm 1 (knowledge base,
  ILC, then PI2 with random exploration whose diagonal shape adapts); :mod:`.plots`: the
  figures.

The cup: R = 4 cm, H = 10 cm, h = 9.4 cm (6 mm freeboard; the sensor starts to read at 4 mm and
counts a spill from 5 mm). Defaults of Algorithm 1: ILC xi_nu = 0.1, xi_d = 0.05 1/(s V),
nu_max = 1 1/s, eta = 0.08, kappa = 1, delta_t = 0.1 s, floor nu_min = 0.33 1/s; random
exploration std 0.02 1/s per parameter, decay 0.97 per iteration, N_b = 5, h = 10, the
diagonal shape of Sigma adapted at rate 0.4 (bound 3); each trial hands over its shortest
learning trial that the sensor called dry. How these were found, and what the benchmark
measures with them: docs/experiments/liquid.md.
"""

from core.experiments.liquid.config import (
    CUP_WORKSPACE,
    HANDOVERS,
    CupConfig,
    CupPlantConfig,
    HandPathConfig,
    LiquidConfig,
    LiquidCostConfig,
    LiquidIlcConfig,
    LiquidLearnerConfig,
    SpeedPolicyConfig,
)
from core.experiments.liquid.costs import step_costs, step_phases
from core.experiments.liquid.demonstration import (
    CUBE_TIMING,
    HUMAN_CUP_TIMING,
    TASK_VIA_POINTS,
    demonstration,
    knowledge_base_demos,
)
from core.experiments.liquid.ilc import ilc_from_sensor
from core.experiments.liquid.plant import CupPlant, CupTrials
from core.experiments.liquid.plots import plot_liquid
from core.experiments.liquid.policy import SpeedPolicy
from core.experiments.liquid.recorded import (
    PlacedPath,
    check_demonstration,
    place_hand_path,
    recorded_path,
)
from core.experiments.liquid.result import LiquidResult
from core.experiments.liquid.run import run_liquid
from core.experiments.liquid.task import LiquidTask, uniform_speedup_limit

__all__ = [
    "CUP_WORKSPACE",
    "HANDOVERS",
    "CUBE_TIMING",
    "HUMAN_CUP_TIMING",
    "TASK_VIA_POINTS",
    "CupConfig",
    "CupPlantConfig",
    "HandPathConfig",
    "LiquidConfig",
    "LiquidCostConfig",
    "LiquidIlcConfig",
    "LiquidLearnerConfig",
    "SpeedPolicyConfig",
    "CupPlant",
    "CupTrials",
    "LiquidResult",
    "LiquidTask",
    "PlacedPath",
    "SpeedPolicy",
    "check_demonstration",
    "demonstration",
    "ilc_from_sensor",
    "knowledge_base_demos",
    "place_hand_path",
    "plot_liquid",
    "recorded_path",
    "run_liquid",
    "step_costs",
    "step_phases",
    "uniform_speedup_limit",
]
