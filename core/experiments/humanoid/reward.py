"""Eq. (64), the reward of a humanoid trial, and its scales alpha and beta.

r = lambda / (1 + alpha Delta_ZMP) + (1 - lambda) / (1 + beta Delta_d), with Delta_ZMP of
Eq. (65) [m^2] and Delta_d of Eq. (66) [rad^2] (:mod:`core.experiments.humanoid.measures`).

Scale pairings (``RewardConfig.scale_pairing``). The thesis's text pairs
alpha = 1/|q_max - q_min|^2 with Delta_ZMP and beta = 1/d(MSP)^2 with Delta_d; the units say the
reverse. ``"initial"`` takes the stated purpose, "scaling Delta_ZMP and Delta_d into the same
range", literally: alpha = 1/Delta_ZMP and beta = 1/Delta_d of the balanced transfer, so both
terms start at 1/2 of their weight. ``"msp"`` scales both by 1/d(MSP)^2, ``"units"`` takes
alpha = 1/d(MSP)^2 and beta = 1/|q_max - q_min|^2, ``"text"`` alpha = 1/|q_max - q_min|^2 and
beta = 1/d(MSP)^2. On the G1, |q_max - q_min|^2 summed over the 23 joints is about 370 rad^2:
whichever term it scales barely varies over learning (docs/experiments/humanoid.md).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from core.balance import polygon_radius
from core.sim.humanoid import Humanoid

__all__ = ["reward", "reward_scales"]


def reward(zmp_weight: float, alpha: float, beta: float, delta_zmp: Any, delta_d: Any) -> Any:
    """Eq. (64): lambda / (1 + alpha Delta_ZMP) + (1 - lambda) / (1 + beta Delta_d).

    ``delta_zmp`` [m^2] and ``delta_d`` [rad^2] are floats or arrays of one shape.
    """
    lam = zmp_weight
    return lam / (1 + alpha * delta_zmp) + (1 - lam) / (1 + beta * delta_d)


def reward_scales(pairing: str, h: Humanoid, polygon: np.ndarray) -> tuple[float, float]:
    """The scales alpha [1 / m^2] and beta [1 / rad^2] of a pairing (NaN for ``"initial"``).

    ``"initial"`` is set from the balanced transfer's own errors once it has run.
    ``polygon`` (M, 2) [m] is the stance support polygon.
    """
    ranges = float(np.sum((h.upper - h.lower) ** 2))
    d_msp = polygon_radius(polygon) ** 2
    return {"msp": (1 / d_msp, 1 / d_msp), "units": (1 / d_msp, 1 / ranges),
            "text": (1 / ranges, 1 / d_msp), "initial": (np.nan, np.nan)}[pairing]
