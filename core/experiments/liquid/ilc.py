"""The task's ILC step of Algorithm 1 on the speed profile, Eqs. (69)-(72).

From the last trial theta_j and its spill sensor, at the centres x_n of the sigma bins (the last
one also collecting the settle time's b):

    e(x_n) = xi_nu (nu_max - sigma_dot_j(x_n)) - xi_d b(x_n),
    sigma_dot_{j+1}(x_n) = kappa (sigma_dot_j(x_n) + eta e(x_n + delta x_n)),
    delta x_n = -alpha_x sigma_dot_j(x_n) x_n delta_t

(Eq. (72) read with a time step delta_t: the phase change over delta_t, so the error is
anticipated delta_t ahead), then theta by least squares (Eq. (46)). The new sigma_dot is
bounded below by ``ilc.nu_min`` before the fit.
"""

from __future__ import annotations

import numpy as np

from core.experiments.liquid.config import LiquidConfig
from core.experiments.liquid.costs import step_phases
from core.experiments.liquid.policy import SpeedPolicy
from core.learning import speed_ilc_update
from core.trajectory import fit_weights

__all__ = ["ilc_from_sensor"]


def ilc_from_sensor(policy: SpeedPolicy, config: LiquidConfig, theta: np.ndarray,
                    step_voltage: np.ndarray) -> np.ndarray:
    """The ILC step of Algorithm 1 (module docstring).

    Args:
        policy: the speed parameterisation.
        config: the experiment configuration (its ilc, costs and cup groups).
        theta: (1, M) policy of the last trial.
        step_voltage: (N + S,) its max U_s per cost step [V].

    Returns:
        (1, M) policy of the next trial.
    """
    c, n = config.ilc, config.costs.cost_steps
    b = np.asarray(step_voltage, float) - config.cup.threshold
    b_bins = b[:n].copy()
    b_bins[-1] = max(b_bins[-1], b[n:].max())
    x = step_phases(policy, config.costs)[:n]
    nu = policy.sigma_dot(theta[None], x)[0]
    e = c.xi_nu * (c.nu_max - nu) - c.xi_d * b_bins
    new = speed_ilc_update(x, nu, e, policy.dmp.gains.alpha_x, 1.0, c.dt, c.kappa, c.eta)
    new = np.maximum(new, c.nu_min)
    return fit_weights(policy.features(x), (new - 1.0)[:, None])[0][None]
