"""The demonstrations: the task's kinaesthetic demonstration and the knowledge base (Fig. 32).

A demonstration is a smooth path through via points (a natural cubic spline, resampled by arc
length) timed like a person: the speed along the path is a sum of overlapping sin^2 bumps
(start, end as fractions of the duration; share of the path each covers). The task's cup is
carried with careful ends (slow lift, faster transfer, slow set-down); the knowledge base holds
five profiles of two similar tasks along other paths: three pick-and-place moves of a cube
(1.8-2.3 s, one bell) and two cup placings (5.5 and 6.5 s, careful ends).
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicSpline

from core.errors import InvalidParameter

__all__ = [
    "TASK_VIA_POINTS",
    "HUMAN_CUP_TIMING",
    "CUBE_TIMING",
    "demonstration",
    "knowledge_base_demos",
]

TASK_VIA_POINTS = (
    (0.72, -0.30, 0.16), (0.73, -0.29, 0.24), (0.78, -0.08, 0.31),
    (0.74, 0.20, 0.28), (0.67, 0.34, 0.20), (0.66, 0.35, 0.11),
)  # fmt: skip
"""[m] cup path of the task: on the tray, lift, over, down onto the table."""

HUMAN_CUP_TIMING = ((0.0, 0.35, 0.15), (0.25, 0.75, 0.70), (0.65, 1.0, 0.15))
"""Speed bumps (start, end as fractions of the duration; share of the path): careful ends."""

CUBE_TIMING = ((0.0, 0.45, 0.2), (0.25, 0.8, 0.6), (0.6, 1.0, 0.2))
"""Speed bumps of a pick-and-place move: one quick bell with short lift and drop."""

Bumps = tuple[tuple[float, float, float], ...]


def _spline_path(via: np.ndarray, n: int = 4000) -> tuple[np.ndarray, np.ndarray]:
    """Arc length (n,) [m] and points (n, 3) of a natural cubic spline through via points."""
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(via, axis=0), axis=1))])
    p = CubicSpline(chord / chord[-1], via, bc_type="natural")(np.linspace(0.0, 1.0, n))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))])
    return s, p


def _bump_speed(t: np.ndarray, duration: float, bumps: Bumps) -> np.ndarray:
    """Sum of sin^2 bumps (start, end fractions of the duration, area share), (T,) [1/s]."""
    v = np.zeros_like(t)
    for a, b, area in bumps:
        t0, w = a * duration, (b - a) * duration
        inside = (t >= t0) & (t <= t0 + w)
        v[inside] += 2.0 * area / w * np.sin(np.pi * (t[inside] - t0) / w) ** 2
    return v


def demonstration(via: np.ndarray, duration: float, bumps: Bumps = HUMAN_CUP_TIMING,
                  fps: float = 100.0) -> tuple[np.ndarray, np.ndarray]:
    """A recorded move along a smooth path through via points with a human-like timing.

    Args:
        via: (P, 3) via points [m].
        duration: [s].
        bumps: speed bumps (start, end as fractions of the duration; share of the path).
        fps: sample rate [Hz].

    Returns:
        t (T,) [s] and positions (T, 3) [m], at rest at both ends.

    Raises:
        InvalidParameter: duration or fps not > 0, or fewer than two via points.
    """
    via = np.asarray(via, float)
    if via.ndim != 2 or via.shape[0] < 2 or via.shape[1] != 3:
        raise InvalidParameter(f"via must be (P >= 2, 3), got {via.shape}")
    if not (duration > 0 and fps > 0):
        raise InvalidParameter(f"duration and fps must be > 0, got {duration}, {fps}")
    s, p = _spline_path(via)
    t = np.arange(int(round(duration * fps)) + 1) / fps
    v = _bump_speed(t, duration, bumps)
    progress = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))])
    progress *= s[-1] / progress[-1]
    return t, np.stack([np.interp(progress, s, p[:, d]) for d in range(3)], -1)


def knowledge_base_demos() -> list[tuple[np.ndarray, np.ndarray]]:
    """Demonstrations of the two similar tasks (Fig. 32): 3 cube placings, 2 cup placings.

    Returns:
        Five (t (T,), positions (T, 3)) recordings, along paths other than the task's.
    """
    cube = ((0.60, 0.10, 0.12), (0.61, 0.08, 0.22), (0.70, -0.05, 0.26), (0.76, -0.15, 0.20),
            (0.76, -0.16, 0.14))
    cup = ((0.70, 0.30, 0.12), (0.70, 0.29, 0.20), (0.76, 0.05, 0.27), (0.72, -0.20, 0.22),
           (0.70, -0.25, 0.13))
    out = []
    for k, duration in enumerate((1.8, 2.0, 2.3)):
        via = np.asarray(cube) + np.array([0.0, 0.03 * k, 0.01 * k])
        out.append(demonstration(via, duration, CUBE_TIMING))
    for k, duration in enumerate((5.5, 6.5)):
        via = np.asarray(cup) + np.array([0.02 * k, 0.0, 0.0])
        out.append(demonstration(via, duration, HUMAN_CUP_TIMING))
    return out
