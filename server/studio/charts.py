"""Chart data for the studio: pure functions from recordings to uPlot arrays, shared scales.

uPlot draws series over one shared x array. The time cursor is a vertical line: the x sample
at the cursor is repeated, and a ``cursor`` series (on its own 0..1 scale) is 0 at the first
copy and 1 at the second and NaN elsewhere, so uPlot joins exactly those two points
(:func:`with_cursor`). Learning curves of runs are drawn by :mod:`server.studio.run_charts`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from viser import uplot

__all__ = ["with_cursor", "cursor_series", "PHASE_NAMES", "COLORS", "X_LINEAR", "Y_AXES",
           "frame_trajectory", "finite_range", "y_scale", "axes"]

PHASE_NAMES = {0: "knowledge base", 1: "ILC", 2: "random"}
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")
X_LINEAR: dict[str, uplot.Scale] = {"x": uplot.Scale(time=False)}  # seconds, not dates
Y_AXES = (uplot.Axis(), uplot.Axis(size=64))  # room for long tick labels


def finite_range(series: Sequence[np.ndarray], log: bool = False, pad: float = 0.05
                 ) -> tuple[float, float]:
    """A y range that holds every finite value of ``series`` (positive ones for a log axis).

    uPlot's own autoscale reads NaN gaps as values and ends at [NaN, NaN], drawing nothing, so
    every auto-scaled chart gets its range from here.
    """
    values = np.concatenate([np.asarray(s, float).ravel() for s in series]) if series else \
        np.zeros(0)
    values = values[np.isfinite(values)]
    if log:
        values = values[values > 0]
    if values.size == 0:
        return (0.1, 10.0) if log else (0.0, 1.0)
    lo, hi = float(values.min()), float(values.max())
    if log:
        ratio = (hi / lo) ** pad if hi > lo else 2.0
        return lo / ratio, hi * ratio
    span = hi - lo if hi > lo else max(abs(hi), 1.0)
    return lo - pad * span, hi + pad * span


def y_scale(series: Sequence[np.ndarray], log: bool = False) -> uplot.Scale:
    """A fixed, finite y scale for ``series`` (:func:`finite_range`), log when asked."""
    lo, hi = finite_range(series, log)
    return uplot.Scale(auto=False, range=(lo, hi), distr=3 if log else 1)


def axes(x_label: str, y_label: str, y_size: int = 72) -> tuple[uplot.Axis, uplot.Axis]:
    """An x and a y axis with their titles (quantity and unit)."""
    return (uplot.Axis(label=x_label), uplot.Axis(label=y_label, size=y_size))


def with_cursor(x: np.ndarray, ys: Sequence[np.ndarray], k: int) -> tuple[np.ndarray, ...]:
    """UPlot data with a vertical cursor line at sample ``k``.

    Args:
        x: (N,) sorted x values (seconds).
        ys: series, each (N,).
        k: the cursor's index, 0 <= k < N.

    Returns:
        ``(x', *ys', cursor)``, each (N + 1,): sample k repeated, ``cursor`` 0 then 1 there.
    """
    k = int(np.clip(k, 0, len(x) - 1))
    idx = np.r_[np.arange(k + 1), k, np.arange(k + 1, len(x))]
    cursor = np.full(len(idx), np.nan)
    cursor[k], cursor[k + 1] = 0.0, 1.0
    return (np.asarray(x, float)[idx], *(np.asarray(y, float)[idx] for y in ys), cursor)


def cursor_series() -> tuple[uplot.Series, dict[str, uplot.Scale]]:
    """The cursor series and its fixed 0..1 scale."""
    series = uplot.Series(label="now", stroke="#111", width=1.5, scale="cursor",
                          spanGaps=False, points=uplot.Series_Points(show=False))
    return series, {"cursor": uplot.Scale(auto=False, range=(0.0, 1.0)), **X_LINEAR}


def frame_trajectory(t: np.ndarray, position: np.ndarray, frames: int, fps: float
                     ) -> np.ndarray:
    """The hand path sampled at the frame times, (frames, D), by linear interpolation."""
    tf = np.arange(frames) / fps
    return np.stack([np.interp(tf, t, position[:, d]) for d in range(position.shape[1])], 1)
