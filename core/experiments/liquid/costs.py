"""The per-step costs of a transfer, Eqs. (73)-(74), (80), and the learner's activations.

Steps n = 1 .. N are N equal bins of sigma and then ``settle_steps`` equal bins of the settle
time; b_n = max U_s over step n - U_0, r(n) = b_n; terminal r(N + 1) = xi_T T with T the
motion's duration. The learner's Psi(n) are the features of theta at the bin's phase (x(1) for
the settle bins).
"""

from __future__ import annotations

import numpy as np

from core.experiments.liquid.config import LiquidConfig, LiquidCostConfig
from core.experiments.liquid.plant import CupTrials
from core.experiments.liquid.policy import SpeedPolicy

__all__ = ["step_phases", "step_costs"]


def step_phases(policy: SpeedPolicy, costs: LiquidCostConfig) -> np.ndarray:
    """(N + S,) phase of each cost step: sigma-bin centres, then x(1) for the settle bins."""
    centres = (np.arange(costs.cost_steps) + 0.5) / costs.cost_steps
    alpha_x = policy.dmp.gains.alpha_x
    x = np.exp(-alpha_x * centres)
    end = np.exp(-alpha_x)
    return np.concatenate([x, np.full(costs.settle_steps, end)])


def step_costs(trials: CupTrials, config: LiquidConfig) -> np.ndarray:
    """Per-step costs (K, N + S + 1): r(n) = max U_s - U_0 per step, r(N+1) = xi_T T."""
    b = trials.step_voltage - config.cup.threshold
    return np.concatenate([b, config.costs.xi_t * trials.duration[:, None]], 1)
