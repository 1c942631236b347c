"""The forcing-term regression: least squares for the weights w, Eq. (23)-(25), (43), (46).

The targets come from the demonstration's derivatives (:func:`central_differences`); the
weights solve the (optionally ridge-regularised, sample-weighted) normal equations of the
features, one factorisation shared by every DOF (:func:`solve_normal_equations`).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dpotrf, dpotrs

from core.errors import InvalidData, InvalidParameter

__all__ = ["central_differences", "fit_weights", "solve_normal_equations"]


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
    the Cholesky fails (Gram numerically indefinite, condition ~1e16) an LU solve is used; an
    exactly singular Gram raises.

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
