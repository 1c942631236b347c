"""Humanoid imitation (thesis Sections 3.1 and 4.2): direct copy, balanced transfer, then PoWER.

The motion is a recording segment's skeleton stream (``demonstration``) or a built-in motion
(real DeepMimic clips; scripted ones as test fixtures). Its body-part frames are retargeted to
the G1's joints at the data's own rate and low-pass filtered (q_d, read on a 30 Hz clock); the
robot's stance is placed from the person's feet. Then, each in MuJoCo from that stance:

(a) *direct*: q_d is sent to the servos as it is; *balanced*: the task-priority controller
    (Eq. (63)) runs at ``control_rate`` and its output q_r is sent instead.
(b) the balanced q_r is encoded as a DMP and improved by PoWER under reward (64):
    r = lambda / (1 + alpha Delta_ZMP) + (1 - lambda) / (1 + beta Delta_d).

Modules, one concept each: :mod:`.config` (the nested configuration), :mod:`.motions` (the
built-in motions), :mod:`.sources` and :mod:`.check` (where a run's motions come from, and the
check of a demonstration before a run is queued), :mod:`.demonstration` (the demonstrator,
retargeting, the data's rate), :mod:`.scene` (one motion's shared set-up: stance, fall rule,
support plan),
:mod:`.plant` (the MuJoCo rollouts, direct and balanced), :mod:`.measures` (Delta_ZMP (65),
Delta_d (66), ZMP inside the polygon), :mod:`.reward` (Eq. (64) and its scales),
:mod:`.policy` (the DMP and its blend parameterisation), :mod:`.whole_body` (CoG preview shift,
balanced feed-forward), :mod:`.learning` (PoWER), :mod:`.run` (:func:`run_humanoid`),
:mod:`.results` and :mod:`.plots`. How the settings were found: docs/experiments/humanoid.md.
"""

from core.experiments.humanoid.check import check_demonstration
from core.experiments.humanoid.config import (
    ExplorationConfig,
    HumanoidConfig,
    LearnerConfig,
    PolicyConfig,
    RewardConfig,
    StanceConfig,
    SupportConfig,
    TrackerConfig,
)
from core.experiments.humanoid.plots import plot_humanoid
from core.experiments.humanoid.results import HumanoidResult, Measures, MotionResult
from core.experiments.humanoid.run import run_humanoid

__all__ = [
    "HumanoidConfig",
    "TrackerConfig",
    "StanceConfig",
    "SupportConfig",
    "PolicyConfig",
    "LearnerConfig",
    "ExplorationConfig",
    "RewardConfig",
    "HumanoidResult",
    "MotionResult",
    "Measures",
    "run_humanoid",
    "plot_humanoid",
    "check_demonstration",
]
