"""The multi-DOF via-point task (thesis Sec. 4.3, as in Theodorou, Buchli & Schaal 2010).

A 10-link planar arm (links 0.1 m) moves in 0.5 s from fully extended (q = 0) to the half-circle
configuration (:func:`core.sim.planar_arm.semicircle_configuration`); its tip should pass the via
point (0.5, 0.5) m at t = 300 ms. The policy is a joint-space DMP with 5 basis functions per
joint, theta = the forcing weights (10, 5), start and goal fixed by the task.

- :mod:`.config`: :class:`ViaPointConfig` and its groups (demonstration, hand_path, learner,
  dmp, arm, costs, ilc).
- :mod:`.recorded`: a person's demonstration as the first policy (``demonstration: {recording,
  start, end}``): the segment's hand path placed on the arm's plane by a stated rule
  (``hand_path``), its joint path by IK, the DMP fitted to it; the via point and its time are
  the user's. :func:`check_demonstration` refuses an unusable segment before a run is queued.
- :mod:`.task`: :class:`ViaPointTask`, the trajectories and the costs of Eqs. (77)-(78) with
  K_a = 0.1, K_u = 0.5, K_vp = 1e8; DMP gains alpha_z = 25, beta_z = 6.25 and alpha_x = 1.
- :mod:`.ilc`: the ILC step of Algorithm 1 (Eq. (68) with Eq. (79)), kappa = 1, eta = 0.4.
- :mod:`.run`: :func:`run_via_point` compares plain PI2 (Algorithm 1 with random exploration
  only) and directed exploration (Algorithm 1 with the ILC step, no knowledge base:
  N_kb = 0), each over ``series`` seeds, with the same learning parameters (std 5, decay
  0.99, 10 trials per random iteration, N_b = 10).
- :mod:`.result`: the learning curves and the summary; :mod:`.plots`: the figures.

Why alpha_x = 1 and how the learning parameters were chosen: docs/experiments/via_point.md.
"""

from core.experiments.via_point.config import (
    METHODS,
    PLANES,
    PlanarArmConfig,
    TipPathConfig,
    ViaPointConfig,
    ViaPointCostConfig,
    ViaPointDmpConfig,
    ViaPointIlcConfig,
    ViaPointLearnerConfig,
)
from core.experiments.via_point.ilc import fit_dmp_weights, ilc_error, inverse_kinematics
from core.experiments.via_point.plots import plot_via_point
from core.experiments.via_point.recorded import (
    TipPath,
    check_demonstration,
    place_tip_path,
    recorded_tip_path,
)
from core.experiments.via_point.result import MethodCurves, ViaPointResult, rollouts_to_reach
from core.experiments.via_point.run import run_via_point
from core.experiments.via_point.task import ViaPointTask

__all__ = [
    "METHODS",
    "PLANES",
    "PlanarArmConfig",
    "TipPath",
    "TipPathConfig",
    "ViaPointConfig",
    "ViaPointCostConfig",
    "ViaPointDmpConfig",
    "ViaPointIlcConfig",
    "ViaPointLearnerConfig",
    "ViaPointTask",
    "MethodCurves",
    "ViaPointResult",
    "check_demonstration",
    "fit_dmp_weights",
    "ilc_error",
    "inverse_kinematics",
    "place_tip_path",
    "plot_via_point",
    "recorded_tip_path",
    "rollouts_to_reach",
    "run_via_point",
]
