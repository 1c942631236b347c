"""Log-space numerics shared by the probabilistic models (PHMM, extraction).

Probabilities with structural zeros (a left-right model's transitions, a start vector) are
taken to log space with log 0 = -inf, and sums of probabilities are formed there by log-sum-exp,
so that no state underflows to zero however unlikely it is.

scipy.special.logsumexp computes the same function; this one is kept because it is 3-7x
faster on the small arrays of the forward recursions and is bit-for-bit what the models were
tested with.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ["logsumexp", "safe_log"]


def logsumexp(a: NDArray[np.float64], axis: int = -1) -> NDArray[np.float64]:
    """Stable log-sum-exp along an axis; all -inf gives -inf without a warning.

    Args:
        a: values [nats], any shape.
        axis: the axis summed over.

    Returns:
        log sum_i exp(a_i) along ``axis`` (the axis removed).
    """
    m = np.max(a, axis=axis, keepdims=True)
    m = np.where(np.isfinite(m), m, 0.0)
    with np.errstate(divide="ignore"):
        return np.log(np.sum(np.exp(a - m), axis=axis)) + np.squeeze(m, axis=axis)


def safe_log(p: NDArray[np.float64]) -> NDArray[np.float64]:
    """Log p elementwise with log 0 = -inf and no divide-by-zero warning."""
    with np.errstate(divide="ignore"):
        return np.log(p)
