"""Input checks shared by the movement primitives: finite arrays, demonstrations, shapes, dicts.

Each check returns the value as a float array (or float) and raises a project exception whose
message names the argument and what is allowed.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from core.errors import InvalidData, InvalidParameter, ShapeMismatch

__all__ = [
    "check_batch",
    "check_demo",
    "check_finite",
    "check_keys",
    "check_positive",
    "check_vector",
]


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
