"""The AL-DMP's speed profile sigma_dot(x), Eq. (44)-(46), fitted to keep the demonstration's time.

sigma_dot(x) = 1 + sum_j v_j psi_j(x) x / sum_j psi_j(x)  (45), x = exp(-alpha_x sigma), and the
time to travel the path is the quadrature D(v) = int_0^1 d sigma / sigma_dot(x(sigma)).

Why the plain least squares (46) comes out short. A demonstration from rest to rest has
sigma_dot -> 0 at both ends, and near them sigma_dot grows like a root of sigma (sigma^(2/3)
for a start with zero acceleration: y ~ t^3). No sum of smooth Gaussians spaced 1/(M - 1)
apart in sigma follows that cusp, so the fit is too fast within the first and last few
thousandths of the path, where the demonstration spends a few percent of its time (for a
min-jerk law, 4.5 % of its duration in the first 0.1 % of sigma). The fit's error is small in
sigma_dot (about 1e-2 rms), but the time depends on 1 / sigma_dot and its sensitivity
dD/d sigma_dot = -1 / sigma_dot^2 is largest exactly there: the reproduced duration comes out
1-3.5 % short, and every later sample of a reproduction in time runs that much early.

The fit here is (46) subject to one equality, the demonstration's duration:

    min_v  sum_k (sigma_dot(x_k; v) - sigma_dot_k)^2 (+ ridge |v|^2)   s.t.   D(v) = T.

D is the integral of the reproduction (:func:`core.trajectory.integration.progress_times`,
sigma_dot clamped at the speed floor), computed by composite Gauss-Legendre (200 panels of 8
nodes: relative error ~1e-7 or less on the test paths, where the rollout's Simpson rule on its
default 1000 sigma steps is within ~5e-5), so that the constraint holds whatever grid a
reproduction uses rather than on one grid's rounding. The constraint is
solved by Newton steps on its linearisation (each step the least-squares solution closest to
the linearised constraint, Lagrange multiplier in closed form), with step halving; its
gradient dD/dv_j = -int psi_j x / (sum psi) / sigma_dot^2 d sigma puts the correction where
the time is spent, at the slow ends.
"""

from __future__ import annotations

import numpy as np

from core.errors import InvalidData
from core.trajectory.basis import GaussianBasis
from core.trajectory.integration import RateFn
from core.trajectory.regression import solve_normal_equations

__all__ = ["DURATION_PANELS", "fit_speed_weights", "profile_duration", "speed_rate"]

DURATION_PANELS = 200
"""Panels of the duration's quadrature: composite 8-point Gauss-Legendre on sigma in [0, 1]."""
_GAUSS_NODES = 8

_RTOL = 1e-6  # relative; the rollout's default grid is good to ~5e-5
_MAX_NEWTON = 50


def speed_rate(basis: GaussianBasis, v: np.ndarray, floor: float) -> RateFn:
    """max(sigma_dot(x), floor) and its x-derivative, Eq. (45); v (K, M)."""

    def rate(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m = np.einsum("k...m,km->k...", basis.normalized(x), v)
        dm = np.einsum("k...m,km->k...", basis.normalized_derivative(x), v)
        r = 1.0 + m * x
        low = r < floor
        return np.where(low, floor, r), np.where(low, 0.0, dm * x + m)

    return rate


def _quadrature(alpha_x: float, panels: int) -> tuple[np.ndarray, np.ndarray]:
    """Phases (P,) and weights (P,) of composite 8-point Gauss-Legendre on sigma in [0, 1].

    P = 8 ``panels``; the phases are x(sigma) = exp(-alpha_x sigma) at the nodes.
    """
    g, w = np.polynomial.legendre.leggauss(_GAUSS_NODES)
    edges = np.linspace(0.0, 1.0, panels + 1)
    half = 0.5 * np.diff(edges)[:, None]
    sigma = (0.5 * (edges[:-1] + edges[1:]))[:, None] + half * g
    return np.exp(-alpha_x * sigma.ravel()), (half * w).ravel()


def profile_duration(basis: GaussianBasis, v: np.ndarray, floor: float, alpha_x: float,
                     panels: int = DURATION_PANELS) -> float:
    """D(v) = int_0^1 d sigma / max(sigma_dot, floor) [s] (composite Gauss-Legendre).

    Args:
        basis: the speed basis (M functions).
        v: (M,) speed weights.
        floor: speed floor [1/s].
        alpha_x: phase decay.
        panels: panels of 8 Gauss nodes on sigma in [0, 1].
    """
    x, q = _quadrature(alpha_x, panels)
    return _Duration(basis.features(x), q, floor)(v)[0]


class _Duration:
    """D(v) and dD/dv (M,) on fixed quadrature nodes (features (P, M), weights (P,))."""

    def __init__(self, feats: np.ndarray, q: np.ndarray, floor: float) -> None:
        self.feats, self.q, self.floor = feats, q, floor

    def __call__(self, v: np.ndarray) -> tuple[float, np.ndarray]:
        r = 1.0 + self.feats @ v
        free = r > self.floor
        r = np.where(free, r, self.floor)
        return float(self.q @ (1.0 / r)), -((self.q * free / r**2) @ self.feats)


def fit_speed_weights(basis: GaussianBasis, x: np.ndarray, sigma_dot: np.ndarray,
                      duration: float | None, floor: float, alpha_x: float,
                      ridge: float = 0.0) -> np.ndarray:
    """Speed weights v (M,): Eq. (46) in the least-squares sense, with D(v) = duration.

    Args:
        basis: the speed basis (M functions).
        x: (T,) phases x(sigma_k) of the demonstration's samples.
        sigma_dot: (T,) the demonstration's sigma_dot_k = |y'_k| / Trapzd(T) [1/s], Eq. (44).
        duration: T, the demonstration's (moving) duration [s]; None for the plain least
            squares (46) without the constraint.
        floor: the speed floor [1/s] the reproduction clamps sigma_dot at.
        alpha_x: phase decay.
        ridge: ridge coefficient of the least squares.

    Returns:
        (M,) speed weights.

    Raises:
        InvalidData: the regression is singular, or no speed profile of the basis above the
            floor takes ``duration`` (the Newton steps stall).
    """
    gram, rhs = basis.normal_equations(x, (sigma_dot - 1.0)[:, None])
    v_ls = solve_normal_equations(gram, rhs, ridge)[0]
    if duration is None:
        return v_ls
    grid_x, q = _quadrature(alpha_x, DURATION_PANELS)
    duration_of = _Duration(basis.features(grid_x), q, floor)
    v = v_ls
    d, g = duration_of(v)
    for _ in range(_MAX_NEWTON):
        miss = duration - d
        if abs(miss) <= _RTOL * duration:
            return v
        u = solve_normal_equations(gram, g[:, None], ridge)[0]  # (G + ridge I)^-1 g
        step = v_ls + (miss + g @ (v - v_ls)) / (g @ u) * u - v
        v, d, g = _halving(duration_of, v, step, duration, abs(miss))
    raise _unmatched(duration, abs(duration - d))


def _halving(duration_of: _Duration, v: np.ndarray, step: np.ndarray, duration: float,
             miss: float) -> tuple[np.ndarray, float, np.ndarray]:
    """The first of v + step, v + step / 2, ... that misses the duration by less than before."""
    for k in range(40):
        trial = v + 0.5**k * step
        d, g = duration_of(trial)
        if abs(duration - d) < miss:
            return trial, d, g
    raise _unmatched(duration, miss)


def _unmatched(duration: float, miss: float) -> InvalidData:
    return InvalidData(
        f"no speed profile above the speed floor takes the demonstration's {duration:.6g} s "
        f"(the closest misses by {miss:.3g} s): it creeps slower than the floor for too long, "
        f"e.g. a rest at its start or end that is not still; trim it, or lower floor_fraction")
