"""The integration engine: many DOFs and rollouts of one primitive on a common time grid.

The speed factor (nu(x) for the DMP, Eq. (26)-(29); sigma_dot(x) for the AL-DMP, Eq. (51)-(53))
multiplies every derivative by the same rate r(x) = dp/dt: it is a change of the time variable.
The primitive is solved on a uniform p-grid (:mod:`core.trajectory.discretization`); the time
of each grid node is the quadrature t(p) = int dp / r(x(p)) (Simpson's rule per interval,
O(h^5) per interval); positions at the requested times come from cubic Hermite interpolation
in p with the exact node derivatives (O(h^4)). A speed change therefore cannot move the traced
path: positions stay on the same p-parametrised curve. Without a speed factor the nodes are the
output grid itself (:func:`simulate`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from core.errors import InvalidParameter
from core.trajectory.basis import GaussianBasis
from core.trajectory.checks import check_batch, check_positive
from core.trajectory.discretization import Gains, discretize, node_responses

__all__ = [
    "DMPState",
    "LinearRollout",
    "RateFn",
    "Rollout",
    "System",
    "advance",
    "grid_steps",
    "linear_rollout",
    "progress_times",
    "simulate",
]

RateFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


@dataclass(frozen=True)
class Rollout:
    """K rollouts on a common time grid.

    Attributes:
        t: (T,) time [s].
        position: (K, T, D) y.
        velocity: (K, T, D) dy/dt.
        acceleration: (K, T, D) d2y/dt2.
        phase: (K, T) phase x.
        progress: (K, T) progress p: plain DMP time s [s], or normalised arc length sigma.
        duration: (K,) time [s] at which the progress reaches its end (tau, or sigma = 1).
    """

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    phase: np.ndarray
    progress: np.ndarray
    duration: np.ndarray


@dataclass(frozen=True)
class System:
    """Everything the engine needs about one primitive (internal)."""

    gains: Gains
    tau_p: float
    basis: GaussianBasis
    goal: np.ndarray
    start: np.ndarray
    end_progress: float


def _node_states(sys: System, resp: np.ndarray, feats: np.ndarray, w: np.ndarray,
                 z0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u, z, f at the nodes, each (K, J, D), for weights w (K, D, N) and z0 (K, D)."""
    k, d, n = w.shape
    wt = w.transpose(2, 0, 1).reshape(n, k * d)
    u0 = sys.start - sys.goal

    def lin(row: int) -> np.ndarray:
        forced = (resp[row, :, 2:] @ wt).reshape(-1, k, d).transpose(1, 0, 2)
        return (forced + resp[row, :, 0, None] * u0
                + resp[row, None, :, 1, None] * z0[:, None, :])

    f = (feats @ wt).reshape(-1, k, d).transpose(1, 0, 2)
    return lin(0), lin(1), f


def _dz(sys: System, u: np.ndarray, z: np.ndarray, f: np.ndarray) -> np.ndarray:
    """dz/dp, Eq. (17) / (33)."""
    g = sys.gains
    return (-g.alpha_z * g.beta_z * u - g.alpha_z * z + f) / sys.tau_p


def _hermite(v0, d0, v1, d1, s, h):
    """Cubic Hermite interpolation at local coordinate s in [0, 1] over an interval of size h."""
    s2 = s * s
    s3 = s2 * s
    return ((2 * s3 - 3 * s2 + 1) * v0 + (s3 - 2 * s2 + s) * h * d0
            + (-2 * s3 + 3 * s2) * v1 + (s3 - s2) * h * d1)


def progress_times(rate: RateFn, sys: System, p: np.ndarray, k: int):
    """Time of each progress node per rollout, t(p) = int_0^p dp' / r(x(p')), Simpson per interval.

    Args:
        rate: r(x) -> (r, dr/dx) for x (K, ...).
        sys: the primitive.
        p: (J,) uniform progress nodes from 0.
        k: number of rollouts K.

    Returns:
        t_nodes (K, J) [s], rate at the nodes (K, J).

    Raises:
        InvalidParameter: the rate is not > 0 somewhere on the grid.
    """
    h = p[1] - p[0]
    x = np.exp(-sys.gains.alpha_x * p / sys.tau_p)
    xm = np.exp(-sys.gains.alpha_x * (p[:-1] + 0.5 * h) / sys.tau_p)
    r, _ = rate(np.broadcast_to(x, (k, p.size)))
    rm, _ = rate(np.broadcast_to(xm, (k, p.size - 1)))
    if np.any(r <= 0) or np.any(rm <= 0):
        raise InvalidParameter(f"the speed factor must stay > 0, got min "
                               f"{min(r.min(), rm.min()):.3g}; change the speed weights")
    dt = h / 6.0 * (1.0 / r[:, :-1] + 4.0 / rm + 1.0 / r[:, 1:])
    return np.concatenate([np.zeros((k, 1)), np.cumsum(dt, axis=1)], axis=1), r


def _node_times(rate: RateFn, sys: System, h: float, k: int, t_max: float):
    """Progress nodes and their times per rollout, long enough to reach t_max.

    Returns:
        p (J,), t_nodes (K, J), rate at nodes (K, J).
    """
    span = sys.end_progress
    for _ in range(60):
        j = int(np.ceil(span / h - 1e-9)) + 1
        p = h * np.arange(j)
        tn, r = progress_times(rate, sys, p, k)
        if tn[:, -1].min() >= t_max:
            last = max(int(np.searchsorted(tn[i], t_max)) for i in range(k)) + 2
            last = min(max(last, int(round(sys.end_progress / h)) + 1), j)
            return p[:last], tn[:, :last], r[:, :last]
        span *= 2.0
    raise InvalidParameter(f"the movement does not reach t = {t_max} s; the speed factor is "
                           f"too small")


def _locate(tn: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Interval index per rollout and output time, (K, T), in [0, J - 2]."""
    idx = np.stack([np.searchsorted(row, t, side="right") - 1 for row in tn])
    return np.clip(idx, 0, tn.shape[1] - 2)


def simulate(sys: System, w: np.ndarray, z0: np.ndarray, dt: float, n_steps: int,
             rate: RateFn | None, h: float | None) -> Rollout:
    """Run K rollouts of one primitive on the grid t_n = n dt, n < n_steps.

    Args:
        sys: the primitive.
        w: (K, D, N) forcing weights.
        z0: (K, D) initial z per rollout.
        dt: output time step [s].
        n_steps: number of output samples T.
        rate: None for r = 1 (nodes are the output grid), else r(x) -> (r, dr/dx) for
            x (K, ...).
        h: progress step of the node grid (used only when rate is given).

    Returns:
        The rollouts.
    """
    k = w.shape[0]
    t = dt * np.arange(n_steps)
    if rate is None:
        return _simulate_plain(sys, w, z0, t)
    if h is None:
        raise InvalidParameter("a speed factor needs the progress step h of the node grid")
    ax = sys.gains.alpha_x
    p, tn, rn = _node_times(rate, sys, h, k, t[-1])
    feats = sys.basis.features(np.exp(-ax * p / sys.tau_p))
    un, zn, fn = _node_states(sys, node_responses(sys.gains, sys.tau_p, h, feats), feats, w, z0)
    u, z, prog = _retime(sys, p, tn, rn, un, zn, fn, t, h)
    x = np.exp(-ax * prog / sys.tau_p)
    f = np.einsum("ktn,kdn->ktd", sys.basis.features(x), w)
    r, dr = rate(x)
    dur = _duration(p, tn, sys.end_progress)
    tp = sys.tau_p
    vel = r[..., None] * z / tp
    dr_dt = dr * (-ax * x / tp) * r
    acc = r[..., None] ** 2 * _dz(sys, u, z, f) / tp + dr_dt[..., None] * z / tp
    return Rollout(t, sys.goal + u, vel, acc, x, prog, dur)


def _simulate_plain(sys: System, w: np.ndarray, z0: np.ndarray, t: np.ndarray) -> Rollout:
    """Rollouts without a speed factor: the nodes are the output grid t (T,).

    Position, velocity and acceleration are affine in w with (T, N) matrices shared by every
    rollout and DOF (responses to each basis feature, Eq. (17)-(18)), and affine in the start
    offset u0 = y0 - g, the initial z and the goal. One matrix product, (3 T, N + 3) responses
    by (N + 3, K D) coefficients [w; u0; z0; g], gives all three for the whole batch; the
    arrays returned are (K, T, D) views of it.
    """
    k, d, n = w.shape
    g, tp = sys.gains, sys.tau_p
    x = np.exp(-g.alpha_x * t / tp)
    feats = sys.basis.features(x)
    resp = node_responses(g, tp, t[1] - t[0], feats)  # (2, T, 2 + N): u0, z0, features
    mats = np.zeros((3, t.size, n + 3))
    mats[0, :, :n] = resp[0, :, 2:]
    mats[0, :, n:n + 2] = resp[0, :, :2]
    mats[0, :, n + 2] = 1.0
    np.multiply(resp[1, :, 2:], 1.0 / tp, out=mats[1, :, :n])
    np.multiply(resp[1, :, :2], 1.0 / tp, out=mats[1, :, n:n + 2])
    acc = mats[2, :, :n + 2]
    np.multiply(mats[0, :, :n + 2], -g.alpha_z * g.beta_z / tp**2, out=acc)
    acc -= (g.alpha_z / tp) * mats[1, :, :n + 2]
    acc[:, :n] += feats / tp**2
    coef = np.empty((n + 3, k, d))
    coef[:n] = w.transpose(2, 0, 1)
    coef[n] = sys.start - sys.goal
    coef[n + 1] = z0
    coef[n + 2] = sys.goal
    out = (mats.reshape(-1, n + 3) @ coef.reshape(n + 3, k * d)).reshape(3, t.size, k, d)
    pos, vel, acc = (a.transpose(1, 0, 2) for a in out)
    phase = np.broadcast_to(x, (k, t.size)).copy()
    prog = np.broadcast_to(t, (k, t.size)).copy()
    return Rollout(t, pos, vel, acc, phase, prog, np.full(k, sys.end_progress))


def _retime(sys, p, tn, rn, un, zn, fn, t, h):
    """Positions and z at output times by Hermite interpolation in time and in progress."""
    idx = _locate(tn, t)
    kk = np.arange(tn.shape[0])[:, None]
    t0, t1 = tn[kk, idx], tn[kk, idx + 1]
    span = t1 - t0
    prog = _hermite(p[idx], rn[kk, idx], p[idx + 1], rn[kk, idx + 1], (t - t0) / span, span)
    s = ((prog - p[idx]) / h)[..., None]
    dzn = _dz(sys, un, zn, fn)
    a = (kk, idx)
    b = (kk, idx + 1)
    tp = sys.tau_p
    u = _hermite(un[a], zn[a] / tp, un[b], zn[b] / tp, s, h)
    z = _hermite(zn[a], dzn[a], zn[b], dzn[b], s, h)
    return u, z, prog


def _duration(p: np.ndarray, tn: np.ndarray, end: float) -> np.ndarray:
    """Time at which each rollout's progress reaches ``end`` (a node when end / h is whole)."""
    return np.array([np.interp(end, p, row) for row in tn])


def advance(sys: System, w: np.ndarray, rate: RateFn | None, state: DMPState,
            dt: float) -> DMPState:
    """One online step of length dt: RK4 for the progress, exact hold step for (y, z).

    The same discretisation as :func:`simulate` when rate is None; for a rate, the progress
    increment comes from RK4 on dp/dt = r(x(p)).
    """
    ax, tp = sys.gains.alpha_x, sys.tau_p

    def r_of(p: float) -> tuple[float, float]:
        if rate is None:
            return 1.0, 0.0
        rr, dd = rate(np.array([[np.exp(-ax * p / tp)]]))
        return float(rr[0, 0]), float(dd[0, 0])

    p0 = state.progress
    k1 = r_of(p0)[0]
    k2 = r_of(p0 + 0.5 * dt * k1)[0]
    k3 = r_of(p0 + 0.5 * dt * k2)[0]
    k4 = r_of(p0 + dt * k3)[0]
    dp = dt * (k1 + 2 * k2 + 2 * k3 + k4) / 6.0 if rate is not None else dt
    phi, g0, g1 = discretize(sys.gains, tp, dp)
    f0, f1 = (sys.basis.features(np.exp(-ax * q / tp)) @ w.T for q in (p0, p0 + dp))
    s = np.stack([state.position - sys.goal, tp * state.velocity / k1])
    s = phi @ s + np.outer(g0, f0) + np.outer(g1, f1)
    r1 = r_of(p0 + dp)[0]
    return DMPState(sys.goal + s[0], r1 * s[1] / tp, p0 + dp, state.time + dt)


@dataclass(frozen=True)
class DMPState:
    """State of an online integration.

    Attributes:
        position: (D,) y.
        velocity: (D,) dy/dt [units/s].
        progress: plain time s [s] (DMP) or sigma (AL-DMP).
        time: wall time t [s].
    """

    position: np.ndarray
    velocity: np.ndarray
    progress: float = 0.0
    time: float = 0.0


@dataclass(frozen=True)
class LinearRollout:
    """Rollout as an affine map of the forcing weights: Y = offset + matrix @ w^T.

    For a fixed start, goal, tau and speed weights, position, velocity and acceleration are
    linear in w (D, N); every DOF shares the same (T, N) matrices.

    Attributes:
        t: (T,) time [s].
        phase: (T,) phase x.
        position_matrix, velocity_matrix, acceleration_matrix: (T, N).
        position_offset, velocity_offset, acceleration_offset: (T, D).
    """

    t: np.ndarray
    phase: np.ndarray
    position_matrix: np.ndarray
    velocity_matrix: np.ndarray
    acceleration_matrix: np.ndarray
    position_offset: np.ndarray
    velocity_offset: np.ndarray
    acceleration_offset: np.ndarray

    def apply(self, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Positions, velocities, accelerations (K, T, D) for weights (K, D, N) or (D, N)."""
        n = self.position_matrix.shape[1]
        w = check_batch("weights", weights, (self.position_offset.shape[1], n))
        k, d, _ = w.shape
        wt = w.transpose(2, 0, 1).reshape(n, k * d)
        out = []
        for m, off in ((self.position_matrix, self.position_offset),
                       (self.velocity_matrix, self.velocity_offset),
                       (self.acceleration_matrix, self.acceleration_offset)):
            out.append(off + (m @ wt).reshape(-1, k, d).transpose(1, 0, 2))
        return out[0], out[1], out[2]


def linear_rollout(sys: System, d: int, z0: np.ndarray, dt: float, n_steps: int,
                   rate: RateFn | None, h: float | None) -> LinearRollout:
    """Build the affine map of :class:`LinearRollout` with two runs of :func:`simulate`."""
    n = sys.basis.n
    base = simulate(sys, np.zeros((1, d, n)), z0, dt, n_steps, rate, h)
    zero = np.zeros(n)
    unit = replace(sys, goal=zero, start=zero)
    cols = simulate(unit, np.eye(n)[None], np.zeros((1, n)), dt, n_steps, rate, h)
    return LinearRollout(base.t, base.phase[0], cols.position[0], cols.velocity[0],
                         cols.acceleration[0], base.position[0], base.velocity[0],
                         base.acceleration[0])


def grid_steps(dt: float, t_end: float) -> int:
    """Number of samples of the grid n dt, n = 0 .. round(t_end / dt)."""
    check_positive("dt", dt)
    check_positive("t_end", t_end)
    n = int(round(t_end / dt)) + 1
    if n < 2:
        raise InvalidParameter(f"t_end={t_end} must be at least one step dt={dt}")
    return n
