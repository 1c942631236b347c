"""The policy: the AL-DMP's speed profile over the fixed path, theta <-> sigma_dot (Eq. (45)).

The demonstration is encoded with the AL-DMP (:class:`core.trajectory.aldmp.ALDMP`); its path
y(sigma) stays fixed and only the speed sigma_dot along it is learned. theta = the AL-DMP speed
weights, rescaled: theta_j = v_j c_j (c_j the centre of basis j), so

    sigma_dot(x) = 1 + sum_j theta_j psi_j(x) x / (c_j sum psi(x)),   x = exp(-alpha_x sigma),

and every theta_j moves sigma_dot by about as much as itself [1/s]. This is the same function
space as v (a fixed linear change of coordinates) and lets one exploration std fit all
parameters; the near-end weights v_j are otherwise ~100x larger than the first ones
(x = 0.01 at sigma = 1). The speed is clamped below at the AL-DMP's speed floor, and the time
t(sigma) follows by the trapezoidal rule on 1 / sigma_dot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.errors import ShapeMismatch
from core.experiments.liquid.config import SpeedPolicyConfig
from core.trajectory import ALDMP

__all__ = ["SpeedPolicy", "check_thetas"]


@dataclass(frozen=True)
class SpeedPolicy:
    """theta (1, M) <-> sigma_dot(x) of an AL-DMP.

    Attributes:
        dmp: the AL-DMP whose speed weights the policy rescales.
    """

    dmp: ALDMP

    @classmethod
    def fit(cls, t: np.ndarray, y: np.ndarray, config: SpeedPolicyConfig) -> SpeedPolicy:
        """The policy of a demonstration t (T,) [s], y (T, 3) [m]."""
        return cls(ALDMP.fit(t, y, config.n_basis, n_speed_basis=config.n_speed_basis))

    @property
    def centers(self) -> np.ndarray:
        """(M,) centres c_j of the speed basis (theta_j = v_j c_j)."""
        return self.dmp.speed_basis.centers

    def theta_from_v(self, v: np.ndarray) -> np.ndarray:
        """Policy theta (1, M) of AL-DMP speed weights v (M,)."""
        return (np.asarray(v, float) * self.centers)[None]

    @property
    def theta0(self) -> np.ndarray:
        """(1, M) the demonstration's own speed profile, theta_1."""
        return self.theta_from_v(self.dmp.speed_weights)

    def phase(self, sigma: np.ndarray) -> np.ndarray:
        """Phase x = exp(-alpha_x sigma) at normalised arc lengths sigma (same shape)."""
        return np.exp(-self.dmp.gains.alpha_x * sigma)

    def features(self, x: np.ndarray) -> np.ndarray:
        """(..., M) d sigma_dot / d theta at phases x: psi_j x / (c_j sum psi)."""
        x = np.asarray(x, float)
        return self.dmp.speed_basis.normalized(x) * (x[..., None] / self.centers)

    def sigma_dot(self, thetas: np.ndarray, x: np.ndarray, scale: float = 1.0) -> np.ndarray:
        """Clamped speed profile scale * max(sigma_dot(x), floor) (K, ...) [1/s], Eq. (45).

        Args:
            thetas: (K, 1, M) policies.
            x: phases (any shape).
            scale: uniform speed-up factor (1: as parameterised).

        Raises:
            ShapeMismatch: thetas is not (K, 1, M).
        """
        th = check_thetas(thetas, self.centers.size)
        raw = 1.0 + np.einsum("...m,km->k...", self.features(x), th[:, 0])
        return scale * np.maximum(raw, self.dmp.speed_floor)

    def timing(self, thetas: np.ndarray, sigma: np.ndarray,
               scale: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
        """t(sigma) (K, J + 1) [s] on the grid sigma (J + 1,), and sigma_dot there [1/s].

        The time is the trapezoidal rule on 1 / sigma_dot, starting at t(0) = 0.
        """
        rate = self.sigma_dot(thetas, self.phase(sigma), scale)
        dt = 0.5 * (1.0 / rate[:, 1:] + 1.0 / rate[:, :-1]) * np.diff(sigma)
        return np.concatenate([np.zeros((len(rate), 1)), np.cumsum(dt, axis=1)], 1), rate


def check_thetas(thetas: np.ndarray, m: int) -> np.ndarray:
    """``thetas`` as a float array, checked to be (K, 1, M).

    Raises:
        ShapeMismatch: another shape.
    """
    th = np.asarray(thetas, float)
    if th.ndim != 3 or th.shape[1:] != (1, m):
        raise ShapeMismatch(f"thetas must be (K, 1, {m}), got {th.shape}")
    return th
