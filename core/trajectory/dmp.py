"""Discrete multi-DOF DMP with temporal scaling nu(x), Eq. (17)-(29).

The transformation system is the LTI system of :mod:`core.trajectory.discretization` in the
plain time s with tau_p = tau; its forcing weights come from the regression of
:mod:`core.trajectory.regression`, and its rollouts from the engine of
:mod:`core.trajectory.integration`, where nu(x), Eq. (29), re-times the plain DMP.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from core.errors import ShapeMismatch
from core.trajectory.basis import GaussianBasis, check_basis_count
from core.trajectory.checks import (
    check_batch,
    check_demo,
    check_finite,
    check_keys,
    check_positive,
    check_vector,
)
from core.trajectory.discretization import Gains, gains_from_dict
from core.trajectory.integration import (
    DMPState,
    LinearRollout,
    RateFn,
    Rollout,
    System,
    advance,
    grid_steps,
    linear_rollout,
    simulate,
)
from core.trajectory.regression import central_differences, solve_normal_equations

__all__ = ["DMP", "nu_rate"]


def nu_rate(basis: GaussianBasis, v: np.ndarray) -> RateFn:
    """nu(x) = 1 + sum v_i psi_i / sum psi_i and its x-derivative, Eq. (29); v (K, M)."""

    def rate(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        r = 1.0 + np.einsum("k...m,km->k...", basis.normalized(x), v)
        dr = np.einsum("k...m,km->k...", basis.normalized_derivative(x), v)
        return r, dr

    return rate


@dataclass(frozen=True)
class DMP:
    """Discrete multi-DOF DMP with optional temporal scaling nu(x), Eq. (17)-(29).

    Attributes:
        weights: (D, N) forcing weights w.
        start: (D,) start y0.
        goal: (D,) goal g.
        tau: duration tau [s].
        basis: forcing basis (N functions).
        speed_weights: (M,) weights v of nu(x), Eq. (29); zeros give nu = 1 (plain DMP).
        speed_basis: basis of nu (M functions).
        gains: system constants.
    """

    weights: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    tau: float
    basis: GaussianBasis
    speed_weights: np.ndarray
    speed_basis: GaussianBasis
    gains: Gains = field(default_factory=Gains)

    def __post_init__(self) -> None:
        w = check_finite("weights", self.weights)
        if w.ndim != 2 or w.shape[1] != self.basis.n:
            raise ShapeMismatch(f"weights must be (D, {self.basis.n}), got {w.shape}")
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "start", check_vector("start", self.start, w.shape[0]))
        object.__setattr__(self, "goal", check_vector("goal", self.goal, w.shape[0]))
        object.__setattr__(self, "tau", check_positive("tau", self.tau))
        object.__setattr__(self, "speed_weights",
                           check_vector("speed_weights", self.speed_weights,
                                        self.speed_basis.n))

    @classmethod
    def fit(cls, t: np.ndarray, y: np.ndarray, n_basis: int = 20, *, ridge: float = 0.0,
            gains: Gains | None = None, spacing: str = "time",
            n_speed_basis: int | None = None) -> DMP:
        """Fit to a demonstration, Eq. (23)-(25): tau = t_T - t_1, g = y_T, y0 = y_1.

        Velocities and accelerations come from central differences (second-order one-sided at
        the ends, :func:`central_differences`); w solves the least squares of Eq. (25) for all
        DOFs at once from the banded normal equations (:meth:`GaussianBasis.normal_equations`:
        activations below 1e-12 of each sample's largest are dropped) by Cholesky.

        Args:
            t: (T,) strictly increasing time [s].
            y: (T, D) positions.
            n_basis: N >= 1.
            ridge: ridge coefficient >= 0.
            gains: system constants (default :class:`Gains`).
            spacing: basis spacing, see :meth:`GaussianBasis.along_phase`.
            n_speed_basis: M basis functions for nu (default N); v starts at zero.

        Returns:
            The fitted DMP (nu = 1).

        Raises:
            InvalidData, ShapeMismatch, InvalidParameter: bad input (see messages).
        """
        gains = gains or Gains()
        t, y = check_demo(t, y, 3)
        m = n_basis if n_speed_basis is None else n_speed_basis
        check_basis_count(n_basis, t.size if ridge == 0 else None)  # before any allocation
        check_basis_count(m)
        basis = GaussianBasis.along_phase(n_basis, gains.alpha_x, spacing)
        speed = basis if m == n_basis else GaussianBasis.along_phase(m, gains.alpha_x, spacing)
        s = t - t[0]
        tau = float(s[-1])
        yd = central_differences(s, y)
        ydd = central_differences(s, yd)
        g = y[-1]
        az, bz = gains.alpha_z, gains.beta_z
        # f_target = tau^2 ydd + az tau yd - az bz (g - y), Eq. (25), built in place
        target = ydd
        target *= tau**2
        target += (az * tau) * yd
        target += (az * bz) * y
        target -= (az * bz) * g
        gram, rhs = basis.normal_equations(np.exp(-gains.alpha_x * s / tau), target)
        w = solve_normal_equations(gram, rhs, ridge)
        return cls(w, y[0].copy(), g.copy(), tau, basis, np.zeros(speed.n), speed, gains)

    # ------------------------------------------------------------ evaluation
    def phase(self, t: np.ndarray) -> np.ndarray:
        """Phase of the plain DMP, x(t) = exp(-alpha_x t / tau), Eq. (22)."""
        return np.exp(-self.gains.alpha_x * np.asarray(t, float) / self.tau)

    def forcing(self, x: np.ndarray) -> np.ndarray:
        """Forcing term f(x) (..., D), Eq. (19)."""
        return self.basis.features(x) @ self.weights.T

    def nu(self, x: np.ndarray) -> np.ndarray:
        """Evaluate the temporal scaling nu at phases x (...), Eq. (29)."""
        return 1.0 + self.speed_basis.normalized(x) @ self.speed_weights

    def features(self, t: np.ndarray) -> np.ndarray:
        """Regressors Psi(t) x(t) (T, N) of the plain DMP (f = features @ w.T), Eq. (19)."""
        return self.basis.features(self.phase(t))

    def activations(self, t: np.ndarray) -> np.ndarray:
        """Normalised activations without the factor x, (T, N), of the plain DMP."""
        return self.basis.normalized(self.phase(t))

    def with_goal(self, goal: np.ndarray) -> DMP:
        """Same DMP with goal g changed."""
        return replace(self, goal=goal)

    def with_start(self, start: np.ndarray) -> DMP:
        """Same DMP with start y0 changed."""
        return replace(self, start=start)

    def with_tau(self, tau: float) -> DMP:
        """Same DMP with duration tau changed (uniform time scaling)."""
        return replace(self, tau=tau)

    def with_speed_weights(self, v: np.ndarray) -> DMP:
        """Same DMP with the nu weights v (M,) changed."""
        return replace(self, speed_weights=v)

    # ------------------------------------------------------------ integration
    def _system(self) -> System:
        return System(self.gains, self.tau, self.basis, self.goal, self.start, self.tau)

    def _z0(self, start_velocity: np.ndarray | None, rate: RateFn | None, k: int) -> np.ndarray:
        d = self.start.size
        if start_velocity is None:
            return np.zeros((k, d))
        r0 = np.ones(k) if rate is None else rate(np.ones((k, 1)))[0][:, 0]
        return self.tau * check_vector("start_velocity", start_velocity, d) / r0[:, None]

    def _rate(self, v: np.ndarray | None, k: int) -> RateFn | None:
        if v is None:
            return None
        v = check_batch("speed_weights", v, (self.speed_basis.n,))
        if v.shape[0] not in (1, k):
            raise ShapeMismatch(f"speed_weights batch {v.shape[0]} != weights batch {k}")
        return nu_rate(self.speed_basis, np.broadcast_to(v, (k, v.shape[1])))

    def rollout(self, dt: float, t_end: float | None = None, *,
                weights: np.ndarray | None = None, speed_weights: np.ndarray | None = None,
                start_velocity: np.ndarray | None = None,
                path_step: float | None = None) -> Rollout:
        """Integrate K rollouts on t_n = n dt up to t_end (default tau), Eq. (17)-(21), (26)-(28).

        Without ``speed_weights`` and with ``self.speed_weights`` all zero, the plain DMP runs on
        the output grid itself. Otherwise nu(x) retimes the plain DMP solved on a grid of step
        ``path_step`` (default dt) in the plain time s.

        Args:
            dt: output time step [s].
            t_end: last output time [s] (default tau).
            weights: (K, D, N) or (D, N) forcing weights (default the fitted w).
            speed_weights: (K, M) or (M,) nu weights (default the model's v).
            start_velocity: (D,) dy/dt at t = 0 (default 0).
            path_step: progress step [s] of the retimed solution.

        Returns:
            Rollout with arrays (K, T, D); progress = plain time s, duration = time at s = tau.
        """
        w = self.weights if weights is None else weights
        w = check_batch("weights", w, self.weights.shape)
        v = speed_weights
        if v is None and np.any(self.speed_weights != 0):
            v = self.speed_weights
        rate = self._rate(v, w.shape[0])
        n = grid_steps(dt, self.tau if t_end is None else t_end)
        h = dt if path_step is None else check_positive("path_step", path_step)
        z0 = self._z0(start_velocity, rate, w.shape[0])
        return simulate(self._system(), w, z0, dt, n, rate, h)

    def linear_map(self, dt: float, t_end: float | None = None, *,
                   speed_weights: np.ndarray | None = None,
                   path_step: float | None = None) -> LinearRollout:
        """Rollout as an affine map of w (fixed start, goal, tau, v), see :class:`LinearRollout`."""
        v = self.speed_weights if speed_weights is None else speed_weights
        rate = self._rate(v, 1) if np.any(np.asarray(v) != 0) or speed_weights is not None \
            else None
        n = grid_steps(dt, self.tau if t_end is None else t_end)
        h = dt if path_step is None else check_positive("path_step", path_step)
        d = self.start.size
        return linear_rollout(self._system(), d, np.zeros((1, d)), dt, n, rate, h)

    def initial_state(self, start_velocity: np.ndarray | None = None) -> DMPState:
        """State at t = 0: y = y0, dy/dt = start_velocity (default 0)."""
        d = self.start.size
        v = np.zeros(d) if start_velocity is None else check_vector("start_velocity",
                                                                    start_velocity, d)
        return DMPState(self.start.copy(), v)

    def step(self, state: DMPState, dt: float) -> DMPState:
        """Advance an online integration by dt [s]; the state may be perturbed in between.

        Exact first-order-hold step of Eq. (17)-(18) in the plain time, whose increment is
        RK4 of ds/dt = nu(x(s)) when v != 0 (exactly dt when nu = 1).
        """
        check_positive("dt", dt)
        rate = self._rate(self.speed_weights, 1) if np.any(self.speed_weights != 0) else None
        return advance(self._system(), self.weights, rate, state, dt)

    # ------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-safe form."""
        return {"type": "DMP", "weights": self.weights.tolist(), "start": self.start.tolist(),
                "goal": self.goal.tolist(), "tau": self.tau, "basis": self.basis.to_dict(),
                "speed_weights": self.speed_weights.tolist(),
                "speed_basis": self.speed_basis.to_dict(),
                "gains": {"alpha_z": self.gains.alpha_z, "beta_z": self.gains.beta_z,
                          "alpha_x": self.gains.alpha_x}}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> DMP:
        """Inverse of :meth:`to_dict`.

        Raises:
            InvalidData: wrong type, missing or unknown keys, bad values.
        """
        check_keys("DMP", data, {"weights", "start", "goal", "tau", "basis", "speed_weights",
                                 "speed_basis", "gains"})
        return cls(np.asarray(data["weights"], float), np.asarray(data["start"], float),
                   np.asarray(data["goal"], float), float(data["tau"]),
                   GaussianBasis.from_dict(data["basis"]),
                   np.asarray(data["speed_weights"], float),
                   GaussianBasis.from_dict(data["speed_basis"]), gains_from_dict(data["gains"]))
