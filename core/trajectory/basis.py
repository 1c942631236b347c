"""Gaussian basis functions over the DMP phase x, Eq. (19)-(20), (29), (45).

psi_i(x) = exp(-h_i (x - c_i)^2). The forcing term uses the normalised activations times the
phase, ``features(x) = psi(x) / sum_j psi_j(x) * x`` (Eq. (19)), so that f = features @ w.

Banding (used by the least-squares fits, :meth:`GaussianBasis.normal_equations`): a Gaussian
is negligible a few widths from its centre, so at each phase only the basis functions whose
activation is at least ``cutoff`` (default 1e-12) times the largest activation there are kept.
The kept set is found without evaluating the others: M bounds min_i h_i (x - c_i)^2 over the
phases (the crossing value of neighbouring Gaussians inside the centres, the distance to the
end centre outside), and every i with h_i (x - c_i)^2 <= M + ln(1 / cutoff) is kept. Each
dropped activation is below cutoff * max_j psi_j(x), so every normalised feature changes by at
most (N - 1) * cutoff relative to the row sum (<= 5e-11 for N = 50).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.errors import InvalidData, InvalidParameter, ShapeMismatch

__all__ = ["GaussianBasis", "MAX_BASIS", "check_basis_count"]

_SPACINGS = ("time", "phase")
_CHUNK = 64  # samples per block of the banded normal equations
_MAX_SHIFT = 50.0  # banding only where every phase is within e^-50 of its nearest activation


MAX_BASIS = 4096
"""Most basis functions: a fit's normal equations are N x N (128 MiB at this N)."""
_CACHED_MAX = 1024  # bases up to this N are cached (at most 128 x 16 kB)


def check_basis_count(n: int, n_samples: int | None = None) -> int:
    """Return ``n`` if it is a usable number of basis functions, before anything is allocated.

    Args:
        n: N, the number of basis functions.
        n_samples: T, the samples a fit would have (None: not checked against data).

    Raises:
        InvalidParameter: N not an integer in [1, MAX_BASIS].
        InvalidData: N above T (the least squares would be underdetermined).
    """
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or not 1 <= n <= MAX_BASIS:
        raise InvalidParameter(f"basis count must be an integer in [1, {MAX_BASIS}], got {n!r}")
    if n_samples is not None and n > n_samples:
        raise InvalidData(f"{n} basis functions need at least {n} samples, got {n_samples}")
    return int(n)


def _check_count(n: int) -> None:
    check_basis_count(n)


def _widths_from_centers(centers: np.ndarray) -> np.ndarray:
    """h_i = 1 / (c_{i+1} - c_i)^2, h_N = h_{N-1} (Sec. 2.2.1.2); h = 1 for a single centre."""
    if centers.size == 1:
        return np.ones(1)
    h = np.empty_like(centers)
    h[:-1] = centers[1:] - centers[:-1]
    h[:-1] **= -2
    h[-1] = h[-2]
    return h


@dataclass(frozen=True)
class GaussianBasis:
    """N Gaussian basis functions on the phase x in (0, 1].

    Attributes:
        centers: (N,) centres c_i on the phase axis [-].
        widths: (N,) inverse squared widths h_i [-].
    """

    centers: np.ndarray
    widths: np.ndarray

    def __post_init__(self) -> None:
        c = np.asarray(self.centers, dtype=float)
        h = np.asarray(self.widths, dtype=float)
        if c.ndim != 1 or c.shape != h.shape or c.size < 1:
            raise ShapeMismatch(f"centers and widths must both be (N,), N >= 1; got "
                                f"{c.shape} and {h.shape}")
        if not (np.isfinite(c).all() and np.isfinite(h).all() and (h > 0).all()):
            raise InvalidParameter("basis centres must be finite and widths finite and > 0")
        object.__setattr__(self, "centers", c)
        object.__setattr__(self, "widths", h)

    @classmethod
    def along_phase(cls, n: int, alpha_x: float, spacing: str = "time") -> GaussianBasis:
        """Basis over the phase range x in [exp(-alpha_x), 1] swept by the movement.

        Args:
            n: number of basis functions N >= 1.
            alpha_x: phase decay alpha_x > 0 (x at the end of the movement is exp(-alpha_x)).
            spacing: "time" puts c_i = exp(-alpha_x (i-1)/(N-1)), evenly spaced in time for
                the time DMP and evenly along the path for the AL-DMP (the thesis's rule,
                Sec. 2.2.1.2); "phase" spaces the centres linearly in x from 1 to
                exp(-alpha_x). Widths always follow h_i = 1/(c_{i+1} - c_i)^2, h_N = h_{N-1}.

        Returns:
            The basis.

        Raises:
            InvalidParameter: n < 1, alpha_x <= 0 or an unknown spacing.
        """
        _check_count(n)
        if not math.isfinite(alpha_x) or alpha_x <= 0:
            raise InvalidParameter(f"alpha_x must be finite and > 0, got {alpha_x!r}")
        if spacing not in _SPACINGS:
            raise InvalidParameter(f"spacing must be one of {_SPACINGS}, got {spacing!r}")
        if cls is not GaussianBasis or n > _CACHED_MAX:
            return cls(*_phase_basis_arrays(int(n), float(alpha_x), spacing))
        return _phase_basis(int(n), float(alpha_x), spacing)

    @property
    def n(self) -> int:
        """Number of basis functions N."""
        return int(self.centers.size)

    def _exponents(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        d = np.subtract.outer(x, self.centers)
        d *= d
        d *= -self.widths
        return d

    def activations(self, x: np.ndarray) -> np.ndarray:
        """Raw activations psi_i(x), Eq. (20).

        Args:
            x: (...) phase values.

        Returns:
            (..., N) activations.
        """
        return np.exp(self._exponents(x))

    def normalized(self, x: np.ndarray) -> np.ndarray:
        """Normalised activations psi_i(x) / sum_j psi_j(x) (rows sum to 1), Eq. (19), (29).

        Computed with the row maximum of the exponent subtracted, so it stays defined where
        every psi underflows.

        Args:
            x: (...) phase values.

        Returns:
            (..., N) normalised activations.
        """
        e = self._exponents(x)
        e -= e.max(axis=-1, keepdims=True)
        np.exp(e, out=e)
        e /= e.sum(axis=-1, keepdims=True)
        return e

    def features(self, x: np.ndarray) -> np.ndarray:
        """Regressors of the forcing term: normalised activations times x, Eq. (19), (45).

        Args:
            x: (...) phase values.

        Returns:
            (..., N) features; f(x) = features(x) @ w for weights w (N,).
        """
        x = np.asarray(x, dtype=float)
        return self.normalized(x) * x[..., None]

    def normalized_derivative(self, x: np.ndarray) -> np.ndarray:
        """d/dx of the normalised activations.

        Args:
            x: (...) phase values.

        Returns:
            (..., N) derivatives.
        """
        x = np.asarray(x, dtype=float)
        p = self.normalized(x)
        dlog = -2.0 * self.widths * np.subtract.outer(x, self.centers)
        return p * (dlog - np.sum(p * dlog, axis=-1, keepdims=True))

    def normal_equations(self, x: np.ndarray, targets: np.ndarray,
                         sample_weights: np.ndarray | None = None,
                         cutoff: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
        """Normal equations of the least squares over the features F = features(x), Eq. (25).

        Returns F^T Q F and F^T Q Y with Q = diag(sample_weights). Where the centres are
        sorted and the phases monotone, only the band of activations above ``cutoff`` of each
        row's largest one is evaluated (module docstring: error bound), block by block of
        64 samples; otherwise (or when the band is the whole basis) the dense features are used.

        Args:
            x: (T,) phases.
            targets: (T, D) regression targets Y.
            sample_weights: (T,) weights q_k >= 0 (default all 1).
            cutoff: relative activation below which a term is dropped, in (0, 1).

        Returns:
            gram (N, N), rhs (N, D).

        Raises:
            InvalidParameter: cutoff outside (0, 1).
        """
        if not 0.0 < cutoff < 1.0:
            raise InvalidParameter(f"cutoff must be in (0, 1), got {cutoff!r}")
        x = np.asarray(x, dtype=float)
        q = None if sample_weights is None else np.asarray(sample_weights, dtype=float)
        if x.size > 1 and x[0] < x[-1]:  # the sums do not depend on the sample order
            x, targets = x[::-1], targets[::-1]
            q = None if q is None else q[::-1]
        band = self._band(x, -np.log(cutoff))
        if band is None:
            f = self.features(x)
            fq = f if q is None else f * q[:, None]
            return fq.T @ f, fq.T @ targets
        return _banded_normal_equations(self, x, targets, q, band)

    def _band(self, x: np.ndarray, log_cutoff: float) -> np.ndarray | None:
        """First basis index of each block's band (nq, W) for non-increasing x, or None."""
        c, h = self.centers, self.widths
        if c.size < 3 or not self._decreasing or (x[1:] > x[:-1]).any():
            return None
        shift = _shift_bound(c, h, float(x[-1]), float(x[0]), self._inner_shift)
        if shift > _MAX_SHIFT:
            return None
        radius = np.sqrt((shift + log_cutoff) / h)
        # rows (x non-increasing) where basis i may be kept: [lo_i, hi_i), widened to monotone
        lo = np.searchsorted(-x, -(c + radius), "left")
        hi = np.searchsorted(-x, -(c - radius), "right")
        lo = np.minimum.accumulate(lo[::-1])[::-1]
        hi = np.maximum.accumulate(hi)
        starts = np.arange(0, x.size, _CHUNK)
        ends = np.minimum(starts + _CHUNK, x.size) - 1
        first = np.searchsorted(hi, starts, "right")
        last = np.searchsorted(lo, ends, "right") - 1
        w = int((last - first).max()) + 1
        if w >= c.size:
            return None
        return np.minimum(first, c.size - w)[:, None] + np.arange(w)

    @functools.cached_property
    def _decreasing(self) -> bool:
        return bool((self.centers[1:] < self.centers[:-1]).all())

    @functools.cached_property
    def _inner_shift(self) -> float:
        """The between-centre part of :func:`_shift_bound` (depends on the basis only)."""
        a, b = self.widths[:-1], self.widths[1:]
        gap = self.centers[:-1] - self.centers[1:]
        return float(np.max(a * b * gap**2 / (np.sqrt(a) + np.sqrt(b)) ** 2))

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-safe form."""
        return {"centers": self.centers.tolist(), "widths": self.widths.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> GaussianBasis:
        """Inverse of :meth:`to_dict`.

        Raises:
            InvalidData: keys missing or unknown.
        """
        if set(data) != {"centers", "widths"}:
            raise InvalidData(f"basis dict needs keys ['centers', 'widths'], got {sorted(data)}")
        return cls(np.asarray(data["centers"], float), np.asarray(data["widths"], float))


@functools.lru_cache(maxsize=128)
def _phase_basis(n: int, alpha_x: float, spacing: str) -> GaussianBasis:
    """The basis of :meth:`GaussianBasis.along_phase`, built once per (N, alpha_x, spacing).

    A pure function of three scalars, so it is cached (for N <= 1024 only: 128 entries of at
    most 16 kB); its arrays are made read-only, so sharing one instance between models is safe.
    """
    basis = GaussianBasis(*_phase_basis_arrays(n, alpha_x, spacing))
    basis.centers.flags.writeable = False
    basis.widths.flags.writeable = False
    return basis


def _phase_basis_arrays(n: int, alpha_x: float, spacing: str) -> tuple[np.ndarray, np.ndarray]:
    u = np.arange(n) / (n - 1) if n > 1 else np.zeros(1)
    if spacing == "time":
        c = np.exp(-alpha_x * u)
    else:
        c = 1.0 - u * (1.0 - np.exp(-alpha_x))
    return c, _widths_from_centers(c)


def _shift_bound(c: np.ndarray, h: np.ndarray, x_min: float, x_max: float,
                 inner: float | None = None) -> float:
    """Upper bound M on min_i h_i (x - c_i)^2 over x in [x_min, x_max], c decreasing.

    Between neighbours a = h_i, b = h_{i+1} at gap g the minimum is largest where the two
    exponents cross: a b g^2 / (sqrt(a) + sqrt(b))^2; beyond the end centres it is the
    distance term of the end centre.
    """
    if inner is None:
        a, b = h[:-1], h[1:]
        gap = c[:-1] - c[1:]
        inner = float(np.max(a * b * gap**2 / (np.sqrt(a) + np.sqrt(b)) ** 2))
    above = h[0] * max(x_max - c[0], 0.0) ** 2
    below = h[-1] * max(c[-1] - x_min, 0.0) ** 2
    return max(inner, above, below)


def _banded_normal_equations(basis: GaussianBasis, x: np.ndarray, y: np.ndarray,
                             q: np.ndarray | None,
                             cols: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """F^T Q F and F^T Q Y from the band of each block of _CHUNK samples (cols (nq, W))."""
    t, n, d = x.size, basis.n, y.shape[1]
    nq, w = cols.shape
    pad = nq * _CHUNK - t
    xq = np.concatenate([x, np.full(pad, x[-1])]) if pad else x
    xq = xq.reshape(nq, _CHUNK, 1)
    e = xq - basis.centers[cols][:, None, :]
    e *= e
    e *= -basis.widths[cols][:, None, :]
    np.exp(e, out=e)
    scale = xq[..., 0] / (e @ np.ones(w))
    scale.reshape(-1)[t:] = 0.0  # padded samples do not count
    e *= scale[..., None]
    eq = e if q is None else e * np.concatenate([q, np.zeros(pad)]).reshape(nq, _CHUNK, 1)
    et = eq.transpose(0, 2, 1)
    yq = (np.concatenate([y, np.zeros((pad, d))]) if pad else y).reshape(nq, _CHUNK, d)
    gi = (cols[:, :, None] * n + cols[:, None, :]).reshape(-1)
    gram = np.bincount(gi, (et @ e).reshape(-1), n * n).reshape(n, n)
    ri = (cols[:, :, None] * d + np.arange(d)).reshape(-1)
    rhs = np.bincount(ri, (et @ yq).reshape(-1), n * d).reshape(n, d)
    return gram, rhs
