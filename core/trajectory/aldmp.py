"""Arc-length DMP (AL-DMP), Eq. (30)-(53): the path in sigma, the speed sigma_dot(x) apart.

The path system (33)-(35) is the DMP's LTI system (:mod:`core.trajectory.discretization`) with
progress p = sigma (normalised arc length) and tau_p = 1, so x(sigma) = exp(-alpha_x sigma) (36).
The timing is the time change (51)-(53): d sigma / dt = sigma_dot(x(sigma)), computed as the
quadrature t(sigma) = int d sigma / sigma_dot. Changing the speed weights v therefore re-times
the same path and cannot move it.

Choices where the thesis leaves room (each stated where it is used):
- Path regression weighted by d sigma per sample (see _fit_path).
- Derivatives: velocity by central differences (39); dy/dsigma = dy/dt / sigma_dot (49)
  rather than (40) (see _fit_path); d2y/dsigma2 by (41); eq. (42)'s alpha_x read as alpha_z.
- Rest at the start or end (samples that do not advance sigma) is trimmed before fitting; the
  model's duration is the moving part. A stop in the middle is rejected (InvalidData): sigma_dot
  is a function of the phase and cannot hold still for a finite time.
- sigma_dot near zero: the fitted (45) can touch or cross zero where the demonstration rests,
  which would make t(sigma) blow up. The rollout uses max(sigma_dot(x), speed_floor), with
  speed_floor = floor_fraction / duration of the demonstration (default 2% of its mean sigma_dot).
- Speed weights: the least squares (46) subject to the reproduced duration equalling the
  demonstration's (:mod:`core.trajectory.speed_profile`: why (46) alone comes out 1-3.5 % short
  on a rest-to-rest demonstration, and how the constraint is solved).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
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
    progress_times,
    simulate,
)
from core.trajectory.regression import solve_normal_equations
from core.trajectory.speed_profile import fit_speed_weights, speed_rate

__all__ = ["ALDMP", "arc_length"]


def arc_length(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """Speed and normalised arc length by the trapezoidal rule, Eq. (30)-(32), (37)-(39).

    Args:
        t: (T,) time [s], strictly increasing (uneven steps allowed).
        y: (T, D) positions.

    Returns:
        speed |dy/dt| (T,), sigma (T,) in [0, 1], path length Trapzd(T) [units of y].

    Raises:
        InvalidData: the path has zero length.
    """
    speed = np.linalg.norm(np.gradient(y, t, axis=0), axis=1)
    ds = 0.5 * (speed[1:] + speed[:-1]) * np.diff(t)
    length = float(ds.sum())
    scale = max(1.0, float(np.abs(y).max()))
    if not length > 1e-12 * scale:
        raise InvalidData(f"the path has zero length ({length:.3g}); the AL-DMP needs motion")
    return speed, np.concatenate([[0.0], np.cumsum(ds)]) / length, length


def _moving_span(t: np.ndarray, sigma: np.ndarray, stop_tol: float) -> tuple[int, int]:
    """First and last+1 sample of the moving part; raises on a stop in the middle."""
    moving = np.diff(sigma) > stop_tol
    first = int(np.argmax(moving))
    last = int(moving.size - np.argmax(moving[::-1]))
    still = np.flatnonzero(~moving[first:last]) + first
    if still.size:
        raise InvalidData(f"the path stops in the middle (t = {t[still[0]]:.4g} .. "
                          f"{t[still[-1] + 1]:.4g} s); the AL-DMP cannot represent a pause: "
                          f"trim it or split the demonstration")
    return first, last + 1


@dataclass(frozen=True)
class ALDMP:
    """Arc-length DMP: path weights w in sigma, speed weights v of sigma_dot(x).

    Attributes:
        weights: (D, N) path forcing weights w, Eq. (43).
        start: (D,) start of the path.
        goal: (D,) goal g.
        basis: path basis (N functions, centres evenly along the path).
        speed_weights: (M,) weights v of sigma_dot(x), Eq. (45)-(46).
        speed_basis: speed basis (M functions).
        length: path length of the demonstration, Trapzd(T) [units of y].
        speed_floor: lower bound [1/s] on sigma_dot used when integrating.
        start_slope: (D,) dy/dsigma at the start, the initial z of the path system. The path
            leaves its start with |dy/dsigma| = length, not at rest (the thesis starts z at 0,
            which would bend the start of every path); in time the start is still at rest
            wherever sigma_dot(1) is ~0.
        gains: system constants.
    """

    weights: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    basis: GaussianBasis
    speed_weights: np.ndarray
    speed_basis: GaussianBasis
    length: float
    speed_floor: float
    start_slope: np.ndarray
    gains: Gains = field(default_factory=Gains)

    def __post_init__(self) -> None:
        w = check_finite("weights", self.weights)
        if w.ndim != 2 or w.shape[1] != self.basis.n:
            raise ShapeMismatch(f"weights must be (D, {self.basis.n}), got {w.shape}")
        object.__setattr__(self, "weights", w)
        object.__setattr__(self, "start", check_vector("start", self.start, w.shape[0]))
        object.__setattr__(self, "goal", check_vector("goal", self.goal, w.shape[0]))
        object.__setattr__(self, "speed_weights",
                           check_vector("speed_weights", self.speed_weights,
                                        self.speed_basis.n))
        object.__setattr__(self, "length", check_positive("length", self.length))
        object.__setattr__(self, "speed_floor", check_positive("speed_floor", self.speed_floor))
        object.__setattr__(self, "start_slope",
                           check_vector("start_slope", self.start_slope, w.shape[0]))

    @classmethod
    def fit(cls, t: np.ndarray, y: np.ndarray, n_basis: int = 30, *,
            n_speed_basis: int | None = None, ridge: float = 0.0, gains: Gains | None = None,
            stop_tol: float = 1e-10, floor_fraction: float = 0.02,
            match_duration: bool = True) -> ALDMP:
        """Fit path and speed to a demonstration, Eq. (37)-(46).

        Args:
            t: (T,) strictly increasing time [s].
            y: (T, D) positions.
            n_basis: N path basis functions >= 1.
            n_speed_basis: M speed basis functions (default N).
            ridge: ridge coefficient >= 0 for both regressions.
            gains: system constants (default :class:`Gains`).
            stop_tol: sigma increments <= stop_tol count as standing still.
            floor_fraction: speed_floor = floor_fraction / moving duration.
            match_duration: fit the speed weights by (46) subject to the reproduced duration
                equalling the demonstration's (:mod:`core.trajectory.speed_profile`); False
                gives the plain least squares (46), which comes out 1-3.5 % short from rest.

        Returns:
            The fitted AL-DMP.

        Raises:
            InvalidData: NaN/inf, too few samples, time not increasing, zero-length path,
                a stop in the middle.
            ShapeMismatch: t and y disagree.
            InvalidParameter: bad counts or coefficients.
        """
        gains = gains or Gains()
        check_positive("floor_fraction", floor_fraction)
        t, y = check_demo(t, y, 3)
        m = n_basis if n_speed_basis is None else n_speed_basis
        check_basis_count(n_basis, t.size if ridge == 0 else None)  # before any allocation
        check_basis_count(m)
        basis = GaussianBasis.along_phase(n_basis, gains.alpha_x, "time")
        speed_basis = basis if m == n_basis else GaussianBasis.along_phase(m, gains.alpha_x,
                                                                           "time")
        speed, sigma, length = arc_length(t, y)
        a, b = _moving_span(t, sigma, stop_tol)
        if b - a < max(3, basis.n if ridge == 0 else 3):
            raise InvalidData(f"only {b - a} moving samples; need at least "
                              f"{max(3, basis.n)} for {basis.n} basis functions")
        t, y, speed, sigma = t[a:b], y[a:b], speed[a:b], sigma[a:b]
        yd = np.gradient(y, t, axis=0)
        w, slope = _fit_path(y, yd, sigma, length, basis, gains, ridge)
        duration = float(t[-1] - t[0])
        floor = floor_fraction / duration
        v = fit_speed_weights(speed_basis, np.exp(-gains.alpha_x * sigma), speed / length,
                              duration if match_duration else None, floor, gains.alpha_x,
                              ridge)
        return cls(w, y[0].copy(), y[-1].copy(), basis, v, speed_basis, length, floor, slope,
                   gains)

    # ------------------------------------------------------------ evaluation
    def sigma_dot(self, x: np.ndarray, speed_weights: np.ndarray | None = None) -> np.ndarray:
        """Evaluate the fitted speed profile at phases x [1/s], Eq. (45), without the floor."""
        v = self.speed_weights if speed_weights is None else speed_weights
        x = np.asarray(x, float)
        return 1.0 + (self.speed_basis.normalized(x) @ v) * x

    def forcing(self, x: np.ndarray) -> np.ndarray:
        """Path forcing term f(x) (..., D), Eq. (33)."""
        return self.basis.features(x) @ self.weights.T

    def with_speed_weights(self, v: np.ndarray, speed_floor: float | None = None) -> ALDMP:
        """Same path with the speed weights v (M,) (and optionally the floor) replaced.

        To transfer another demonstration's speed profile, pass its v and its speed_floor.
        """
        floor = self.speed_floor if speed_floor is None else speed_floor
        return replace(self, speed_weights=v, speed_floor=floor)

    def with_goal(self, goal: np.ndarray) -> ALDMP:
        """Same AL-DMP with goal g changed."""
        return replace(self, goal=goal)

    def with_start(self, start: np.ndarray) -> ALDMP:
        """Same AL-DMP with start changed."""
        return replace(self, start=start)

    def _system(self) -> System:
        return System(self.gains, 1.0, self.basis, self.goal, self.start, 1.0)

    def _rate(self, v: np.ndarray | None, k: int) -> RateFn:
        v = self.speed_weights if v is None else v
        v = check_batch("speed_weights", v, (self.speed_basis.n,))
        if v.shape[0] not in (1, k):
            raise ShapeMismatch(f"speed_weights batch {v.shape[0]} != weights batch {k}")
        return speed_rate(self.speed_basis, np.broadcast_to(v, (k, v.shape[1])),
                               self.speed_floor)

    def durations(self, speed_weights: np.ndarray | None = None,
                  path_steps: int = 1000) -> np.ndarray:
        """Time to reach sigma = 1 per speed-weight set, (K,) [s]: int_0^1 d sigma / sigma_dot."""
        v = self.speed_weights if speed_weights is None else speed_weights
        k = check_batch("speed_weights", v, (self.speed_basis.n,)).shape[0]
        p = np.linspace(0.0, 1.0, _check_steps(path_steps) + 1)
        return progress_times(self._rate(v, k), self._system(), p, k)[0][:, -1]

    def path(self, n_points: int = 1000, weights: np.ndarray | None = None) -> np.ndarray:
        """The path y(sigma) at sigma = k / (n_points - 1), (K, n_points, D), Eq. (33)-(35)."""
        w = check_batch("weights", self.weights if weights is None else weights,
                        self.weights.shape)
        n = _check_steps(n_points - 1) + 1
        z0 = np.broadcast_to(self.start_slope, (w.shape[0], self.start.size))
        return simulate(self._system(), w, z0, 1.0 / (n - 1), n, None, None).position

    def rollout(self, dt: float, t_end: float | None = None, *,
                weights: np.ndarray | None = None, speed_weights: np.ndarray | None = None,
                path_steps: int = 1000) -> Rollout:
        """Integrate K rollouts in time, Eq. (51)-(53), on t_n = n dt up to t_end.

        Args:
            dt: output step [s].
            t_end: last output time [s]; default the longest duration of the K rollouts.
            weights: (K, D, N) or (D, N) path weights (default the fitted w).
            speed_weights: (K, M) or (M,) speed weights (default the fitted v).
            path_steps: sigma-grid steps per unit sigma (step 1 / path_steps).

        Returns:
            Rollout: progress = sigma(t), duration = time at sigma = 1; after its duration a
            rollout continues towards the goal (sigma > 1, sigma_dot -> 1).
        """
        w = check_batch("weights", self.weights if weights is None else weights,
                        self.weights.shape)
        v = self.speed_weights if speed_weights is None else speed_weights
        k = max(w.shape[0], check_batch("speed_weights", v, (self.speed_basis.n,)).shape[0])
        w = np.broadcast_to(w, (k, *w.shape[1:]))
        if t_end is None:
            t_end = float(self.durations(v, path_steps).max())
        n = grid_steps(dt, t_end)
        h = 1.0 / _check_steps(path_steps)
        z0 = np.broadcast_to(self.start_slope, (k, self.start.size))
        return simulate(self._system(), w, z0, dt, n, self._rate(v, k), h)

    def linear_map(self, dt: float, t_end: float | None = None, *,
                   speed_weights: np.ndarray | None = None,
                   path_steps: int = 1000) -> LinearRollout:
        """Rollout as an affine map of the path weights w for fixed v, see LinearRollout."""
        v = self.speed_weights if speed_weights is None else check_vector(
            "speed_weights", speed_weights, self.speed_basis.n)
        if t_end is None:
            t_end = float(self.durations(v, path_steps)[0])
        n = grid_steps(dt, t_end)
        d = self.start.size
        return linear_rollout(self._system(), d, self.start_slope[None], dt, n, self._rate(v, 1),
                              1.0 / _check_steps(path_steps))

    def initial_state(self) -> DMPState:
        """State at t = 0: at the start, velocity sigma_dot(1) * start_slope."""
        r0 = float(self._rate(None, 1)(np.ones((1, 1)))[0][0, 0])
        return DMPState(self.start.copy(), r0 * self.start_slope)

    def step(self, state: DMPState, dt: float) -> DMPState:
        """Advance an online integration of (51)-(53) by dt [s] (state may be perturbed)."""
        check_positive("dt", dt)
        return advance(self._system(), self.weights, self._rate(None, 1), state, dt)

    # ------------------------------------------------------------ serialisation
    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-safe form."""
        return {"type": "ALDMP", "weights": self.weights.tolist(),
                "start": self.start.tolist(), "goal": self.goal.tolist(),
                "basis": self.basis.to_dict(), "speed_weights": self.speed_weights.tolist(),
                "speed_basis": self.speed_basis.to_dict(), "length": self.length,
                "speed_floor": self.speed_floor, "start_slope": self.start_slope.tolist(),
                "gains": {"alpha_z": self.gains.alpha_z, "beta_z": self.gains.beta_z,
                          "alpha_x": self.gains.alpha_x}}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ALDMP:
        """Inverse of :meth:`to_dict`.

        Raises:
            InvalidData: wrong type, missing or unknown keys, bad values.
        """
        check_keys("ALDMP", data, {"weights", "start", "goal", "basis", "speed_weights",
                                   "speed_basis", "length", "speed_floor", "start_slope",
                                   "gains"})
        return cls(np.asarray(data["weights"], float), np.asarray(data["start"], float),
                   np.asarray(data["goal"], float), GaussianBasis.from_dict(data["basis"]),
                   np.asarray(data["speed_weights"], float),
                   GaussianBasis.from_dict(data["speed_basis"]), float(data["length"]),
                   float(data["speed_floor"]), np.asarray(data["start_slope"], float),
                   gains_from_dict(data["gains"]))


def _check_steps(n: int) -> int:
    if not isinstance(n, int | np.integer) or n < 2:
        raise InvalidParameter(f"path_steps must be an integer >= 2, got {n!r}")
    return int(n)


def _fit_path(y: np.ndarray, yd: np.ndarray, sigma: np.ndarray, length: float,
              basis: GaussianBasis, gains: Gains,
              ridge: float) -> tuple[np.ndarray, np.ndarray]:
    """Path weights (D, N) and the start slope dy/dsigma (D,), Eq. (40)-(43).

    dy/dsigma = dy/dt / sigma_dot = length * unit tangent (Eq. (49)) from the time velocities,
    which stay accurate where the sigma spacing is very uneven (a start from rest); a sample at
    exact rest takes the tangent of its nearest moving neighbour. The second derivative is the
    central difference (40)-(41) of that slope. The least squares is weighted by each sample's
    share of sigma (trapezoid weights), so it measures the error evenly along the path rather
    than per time sample; otherwise the samples that bunch up where the demonstration is slow
    dominate, and there a path timed from rest can have a curvature growing like sigma^(-2/3).
    """
    speed = np.linalg.norm(yd, axis=1)
    moving = np.flatnonzero(speed > 0)
    near = moving[np.clip(np.searchsorted(moving, np.arange(speed.size)), 0, moving.size - 1)]
    ys = length * yd[near] / speed[near, None]
    yss = np.gradient(ys, sigma, axis=0)
    az, bz = gains.alpha_z, gains.beta_z
    target = yss - az * (bz * (y[-1] - y) - ys)
    q = np.gradient(sigma)
    gram, rhs = basis.normal_equations(np.exp(-gains.alpha_x * sigma), target, q)
    return solve_normal_equations(gram, rhs, ridge), ys[0]
