"""Discrete multi-DOF DMP with temporal scaling nu(x), Eq. (17)-(29), and the shared integrator.

The transformation system, written in a "progress" variable p (the plain time s for the DMP,
the normalised arc length sigma for the AL-DMP) with time constant tau_p (tau, or 1):

    tau_p z_p = alpha_z (beta_z (g - y) - z) + f(x),   tau_p y_p = z,   x = exp(-alpha_x p / tau_p)

is linear and time invariant in u = y - g and z, driven by f(x(p)). It is discretised exactly
with a first-order hold on f over a uniform p-grid (matrix exponential of the augmented system)
and run as a linear recurrence by a log-depth doubling scan, vectorised across rollouts and DOFs.
The only integration error is the hold: f(x(p)) is replaced by its piecewise-linear interpolant
between grid nodes, an O(h^2) error in f, second order overall (tests check it against DOP853).

The speed factor (nu(x) for the DMP, Eq. (26)-(29); sigma_dot(x) for the AL-DMP, Eq. (51)-(53))
multiplies every derivative by the same rate r(x) = dp/dt: it is a change of the time variable.
The time of each grid node is the quadrature t(p) = int dp / r(x(p)) (Simpson's rule per
interval, O(h^5) per interval); positions at the requested times come from cubic Hermite
interpolation in p with the exact node derivatives (O(h^4)). A speed change therefore cannot
move the traced path: positions stay on the same p-parametrised curve.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from scipy.linalg import expm
from scipy.linalg.lapack import dpotrf, dpotrs

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.trajectory.basis import GaussianBasis

__all__ = [
    "DMP",
    "DMPState",
    "Gains",
    "LinearRollout",
    "Rollout",
    "discretize",
    "fit_weights",
    "lti_scan",
]

RateFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]


# ---------------------------------------------------------------- validation helpers
def check_finite(name: str, a: np.ndarray) -> np.ndarray:
    """Return ``a`` as a float array; raise InvalidData naming ``name`` if it has NaN or inf."""
    a = np.asarray(a, dtype=float)
    if not np.isfinite(a).all():
        bad = int(np.size(a) - np.count_nonzero(np.isfinite(a)))
        raise InvalidData(f"{name} must be finite; it has {bad} NaN or inf values")
    return a


def check_demo(t: np.ndarray, y: np.ndarray, n_min: int) -> tuple[np.ndarray, np.ndarray]:
    """Validate a demonstration: t (T,) strictly increasing, y (T, D), all finite, T >= n_min.

    Raises:
        ShapeMismatch: shapes disagree.
        InvalidData: NaN or inf, too few samples, time not strictly increasing.
    """
    t = check_finite("t", t)
    y = check_finite("y", y)
    if t.ndim != 1 or y.ndim != 2 or y.shape[0] != t.shape[0]:
        raise ShapeMismatch(f"need t (T,) and y (T, D) with the same T; got t {t.shape}, "
                            f"y {y.shape}")
    if t.size < n_min:
        raise InvalidData(f"need at least {n_min} samples, got {t.size}")
    if not (t[1:] > t[:-1]).all():
        k = int(np.argmax(t[1:] <= t[:-1]))
        raise InvalidData(f"t must be strictly increasing; t[{k}]={t[k]!r} >= "
                          f"t[{k + 1}]={t[k + 1]!r}")
    return t, y


def check_vector(name: str, a: Any, n: int) -> np.ndarray:
    """A finite (n,) float vector."""
    a = check_finite(name, a)
    if a.shape != (n,):
        raise ShapeMismatch(f"{name} must have shape ({n},), got {a.shape}")
    return a


def check_batch(name: str, a: Any, shape: tuple[int, ...]) -> np.ndarray:
    """A finite array of ``shape`` or of (K, *shape); returned as (K, *shape)."""
    a = check_finite(name, a)
    if a.shape == shape:
        return a[None]
    if a.ndim != len(shape) + 1 or a.shape[1:] != shape or a.shape[0] < 1:
        raise ShapeMismatch(f"{name} must have shape {shape} or (K, *{shape}), got {a.shape}")
    return a


def check_positive(name: str, v: float) -> float:
    """A finite float > 0."""
    if not math.isfinite(v) or v <= 0:
        raise InvalidParameter(f"{name} must be finite and > 0, got {v!r}")
    return float(v)


def check_keys(kind: str, data: dict[str, Any], keys: set[str]) -> None:
    """Exactly ``keys`` (plus "type" == kind) in a serialised model dict."""
    if data.get("type") != kind:
        raise InvalidData(f"expected a dict of type {kind!r}, got type {data.get('type')!r}")
    got = set(data) - {"type"}
    if got != keys:
        raise InvalidData(f"{kind} dict: missing {sorted(keys - got)}, "
                          f"unknown {sorted(got - keys)}")


# ---------------------------------------------------------------- gains and fitting
@dataclass(frozen=True)
class Gains:
    """Constants of the transformation and canonical systems, Eq. (17), (21).

    Attributes:
        alpha_z: spring-damper gain alpha_z > 0 [-].
        beta_z: stiffness ratio beta_z > 0 [-]; alpha_z / 4 is critical damping.
        alpha_x: phase decay alpha_x > 0 [-]; x = exp(-alpha_x) at the end of the movement.
    """

    alpha_z: float = 25.0
    beta_z: float = 6.25
    alpha_x: float = float(np.log(100.0))

    def __post_init__(self) -> None:
        for name in ("alpha_z", "beta_z", "alpha_x"):
            check_positive(name, getattr(self, name))


def fit_weights(features: np.ndarray, targets: np.ndarray, ridge: float = 0.0,
                sample_weights: np.ndarray | None = None) -> np.ndarray:
    """Least squares (optionally ridge) for forcing weights, Eq. (25), (43), (46).

    Solves min_w sum_k q_k (features_k w - target_k)^2 + ridge |w|^2 per column through the
    normal equations (all columns share one factorisation, see :func:`solve_normal_equations`).

    Args:
        features: (T, N) regressors (normalised activations times x).
        targets: (T, D) target forcing per DOF.
        ridge: ridge coefficient >= 0.
        sample_weights: (T,) q_k >= 0 (default all 1).

    Returns:
        (D, N) weights.

    Raises:
        InvalidParameter: ridge < 0.
        InvalidData: the normal equations are singular (too few distinct phases; add ridge).
    """
    weighted = features if sample_weights is None else features * sample_weights[:, None]
    return solve_normal_equations(weighted.T @ features, weighted.T @ targets, ridge)


def solve_normal_equations(gram: np.ndarray, rhs: np.ndarray, ridge: float = 0.0) -> np.ndarray:
    """Weights (D, N) from the normal equations (gram + ridge I) w^T = rhs.

    Cholesky of the (N, N) Gram matrix. The Gram of the normalised Gaussian features is
    positive definite but not small-conditioned (about 1e5 for 50 basis functions over
    1000 samples, so the weights keep ~11 digits); no ridge is added unless asked for. Where
    the Cholesky fails (Gram numerically indefinite, condition ~1e16) the LU solve is used,
    which is what this function always did; an exactly singular Gram raises.

    Args:
        gram: (N, N) F^T Q F.
        rhs: (N, D) F^T Q Y.
        ridge: ridge coefficient >= 0.

    Returns:
        (D, N) weights.

    Raises:
        InvalidParameter: ridge < 0.
        InvalidData: the normal equations are singular (too few distinct phases; add ridge).
    """
    if not np.isfinite(ridge) or ridge < 0:
        raise InvalidParameter(f"ridge must be finite and >= 0, got {ridge!r}")
    if ridge:
        gram = gram + ridge * np.eye(gram.shape[0])
    chol, info = dpotrf(gram, lower=True, clean=False)
    if info == 0:
        return dpotrs(chol, rhs, lower=True)[0].T
    try:
        w = np.linalg.solve(gram, rhs)
    except np.linalg.LinAlgError as exc:
        raise InvalidData(f"the regression is singular for {gram.shape[0]} basis "
                          f"functions; use fewer basis functions or ridge > 0") from exc
    return w.T


def central_differences(s: np.ndarray, y: np.ndarray) -> np.ndarray:
    """dy/ds by central differences on a non-uniform grid, Eq. (23)-(24), (39).

    The same second-order stencils as ``np.gradient(y, s, axis=0, edge_order=2)``: inside,
    the spacing-weighted mean of the two neighbouring slopes; at the ends, the one-sided
    three-point formula. Written over the slopes so it costs a handful of array operations.

    Args:
        s: (T,) strictly increasing grid, T >= 3.
        y: (T, D) samples.

    Returns:
        (T, D) derivative.
    """
    h = s[1:] - s[:-1]
    if h.max() - h.min() <= 1e-12 * h[0]:
        return _uniform_central_differences(float(h.mean()), y)
    slope = (y[1:] - y[:-1]) / h[:, None]
    wr = (h[:-1] / (h[:-1] + h[1:]))[:, None]  # weight of the right slope
    out = np.empty_like(y)
    np.subtract(slope[1:], slope[:-1], out=out[1:-1])
    out[1:-1] *= wr
    out[1:-1] += slope[:-1]
    a, b = h[0], h[1]
    out[0] = slope[0] - a / (a + b) * (slope[1] - slope[0])
    a, b = h[-2], h[-1]
    out[-1] = slope[-1] + b / (a + b) * (slope[-1] - slope[-2])
    return out


def _uniform_central_differences(h: float, y: np.ndarray) -> np.ndarray:
    """The stencils of :func:`central_differences` on a uniform grid of step h (cheaper)."""
    out = np.empty_like(y)
    np.subtract(y[2:], y[:-2], out=out[1:-1])
    out[1:-1] *= 0.5 / h
    out[0] = (-1.5 * y[0] + 2.0 * y[1] - 0.5 * y[2]) / h
    out[-1] = (1.5 * y[-1] - 2.0 * y[-2] + 0.5 * y[-3]) / h
    return out


# ---------------------------------------------------------------- exact discretisation
def system_matrix(gains: Gains, tau_p: float) -> np.ndarray:
    """(2, 2) matrix A of d/dp [u, z] = A [u, z] + [0, 1/tau_p] f, u = y - g, Eq. (17)-(18)."""
    return np.array([[0.0, 1.0], [-gains.alpha_z * gains.beta_z, -gains.alpha_z]]) / tau_p


def discretize(gains: Gains, tau_p: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact first-order-hold discretisation over a step h.

    s_{n+1} = Phi s_n + G0 f_n + G1 f_{n+1} is exact when f is linear over the step.

    Args:
        gains: system constants.
        tau_p: time constant of the progress variable (tau, or 1 for the AL-DMP).
        h: step in the progress variable.

    Returns:
        Phi (2, 2), G0 (2,), G1 (2,).
    """
    m = np.zeros((4, 4))
    m[:2, :2] = system_matrix(gains, tau_p) * h
    m[1, 2] = h / tau_p
    m[2, 3] = 1.0
    e = expm(m)
    g1 = e[:2, 3]
    return e[:2, :2], e[:2, 2] - g1, g1


def lti_scan(phi: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Solve s_0 = e_0, s_n = Phi s_{n-1} + e_n by a doubling (Hillis-Steele) scan.

    Args:
        phi: (2, 2) transition matrix.
        e: (2, J, C) inputs for C independent columns.

    Returns:
        (2, J, C) states; equal to the sequential recurrence up to round-off.
    """
    s = e.copy()
    flat = s.reshape(2, -1)  # node j, column c at j * C + c: a shift by k nodes is k * C
    c = s.shape[2]
    p = phi.copy()
    k = 1
    while k < s.shape[1]:
        flat[:, k * c:] += p @ flat[:, :-k * c]  # the product is formed before the update
        p = p @ p
        k *= 2
    return s


def node_responses(gains: Gains, tau_p: float, h: float, feats: np.ndarray) -> np.ndarray:
    """Responses on a uniform p-grid to the initial state and to each feature column.

    Args:
        gains: system constants.
        tau_p: progress time constant.
        h: grid step.
        feats: (J, N) features at the nodes.

    Returns:
        (2, J, 2 + N): columns 0, 1 are the responses to u0 = 1 and z0 = 1; column 2 + i is
        the response to the forcing feats[:, i] from rest (rows: u, z).
    """
    phi, g0, g1 = discretize(gains, tau_p, h)
    j, n = feats.shape
    e = np.zeros((2, j, 2 + n))
    e[0, 0, 0] = 1.0
    e[1, 0, 1] = 1.0
    e[:, 1:, 2:] = g0[:, None, None] * feats[None, :-1] + g1[:, None, None] * feats[None, 1:]
    return lti_scan(phi, e)


# ---------------------------------------------------------------- rollout engine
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


# ---------------------------------------------------------------- the DMP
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
        basis = GaussianBasis.along_phase(n_basis, gains.alpha_x, spacing)
        m = n_basis if n_speed_basis is None else n_speed_basis
        speed = basis if m == n_basis else GaussianBasis.along_phase(m, gains.alpha_x, spacing)
        t, y = check_demo(t, y, max(3, n_basis if ridge == 0 else 3))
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


def gains_from_dict(data: dict[str, Any]) -> Gains:
    """Gains from their dict form."""
    if set(data) != {"alpha_z", "beta_z", "alpha_x"}:
        raise InvalidData(f"gains dict needs alpha_z, beta_z, alpha_x; got {sorted(data)}")
    return Gains(float(data["alpha_z"]), float(data["beta_z"]), float(data["alpha_x"]))
