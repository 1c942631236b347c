"""Gaussian basis functions over the DMP phase x, Eq. (19)-(20), (29), (45).

psi_i(x) = exp(-h_i (x - c_i)^2). The forcing term uses the normalised activations times the
phase, ``features(x) = psi(x) / sum_j psi_j(x) * x`` (Eq. (19)), so that f = features @ w.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from core.errors import InvalidData, InvalidParameter, ShapeMismatch

__all__ = ["GaussianBasis"]

_SPACINGS = ("time", "phase")


def _check_count(n: int) -> None:
    if not isinstance(n, int | np.integer) or n < 1:
        raise InvalidParameter(f"basis count must be an integer >= 1, got {n!r}")


def _widths_from_centers(centers: np.ndarray) -> np.ndarray:
    """h_i = 1 / (c_{i+1} - c_i)^2, h_N = h_{N-1} (Sec. 2.2.1.2); h = 1 for a single centre."""
    if centers.size == 1:
        return np.ones(1)
    h = 1.0 / np.diff(centers) ** 2
    return np.append(h, h[-1])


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
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(h)) and np.all(h > 0)):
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
        if not np.isfinite(alpha_x) or alpha_x <= 0:
            raise InvalidParameter(f"alpha_x must be finite and > 0, got {alpha_x!r}")
        if spacing not in _SPACINGS:
            raise InvalidParameter(f"spacing must be one of {_SPACINGS}, got {spacing!r}")
        u = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
        if spacing == "time":
            c = np.exp(-alpha_x * u)
        else:
            c = 1.0 - u * (1.0 - np.exp(-alpha_x))
        return cls(c, _widths_from_centers(c))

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
