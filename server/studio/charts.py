"""Chart data for the studio: pure functions from recordings and run events to uPlot arrays.

uPlot draws series over one shared x array. Two tricks used here:

- the time cursor is a vertical line: the x sample at the cursor is repeated, and a
  ``cursor`` series (on its own 0..1 scale) is 0 at the first copy and 1 at the second and
  NaN elsewhere, so uPlot joins exactly those two points (:func:`with_cursor`);
- a learning curve over several series (seeds, trials) is its mean and a mean +- std band
  (:func:`learning_curve`), with the iterations of each phase of Algorithm 1 as markers.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from viser import uplot

__all__ = ["Curve", "learning_curve", "with_cursor", "cursor_series", "cost_key",
           "PHASE_NAMES", "COLORS", "X_LINEAR", "Y_AXES", "frame_trajectory", "curve_chart",
           "finite_range", "y_scale", "axes"]

PHASE_NAMES = {0: "knowledge base", 1: "ILC", 2: "random"}
COLORS = ("#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2")
X_LINEAR: dict[str, uplot.Scale] = {"x": uplot.Scale(time=False)}  # seconds, not dates
Y_AXES = (uplot.Axis(), uplot.Axis(size=64))  # room for long tick labels
_COST_KEYS = ("cost_mean", "reward", "accuracy", "count")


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


def cost_key(metrics: Mapping[str, Any]) -> str | None:
    """Which metric a learning curve plots: the first of cost_mean, reward, accuracy, count."""
    return next((k for k in _COST_KEYS if k in metrics), None)


@dataclass(frozen=True)
class Curve:
    """A learning curve per method: iterations, mean and std over series, phase per iteration.

    Attributes:
        x: (I,) iterations.
        mean: (M, I) mean over series of the metric (NaN where no series reached it).
        std: (M, I) standard deviation over series.
        phase: (M, I) phase of Algorithm 1 at each iteration (-1 unknown).
        n_series: (M,) how many series (seeds, trials) each method has so far.
        methods: (M,) method indices as reported.
        metric: the metric plotted.
    """

    x: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    phase: np.ndarray
    n_series: np.ndarray
    methods: tuple[int, ...]
    metric: str


def learning_curve(events: Sequence[tuple[int, Mapping[str, Any]]]) -> Curve | None:
    """Aggregate progress events ``(step, metrics)`` into a :class:`Curve`.

    Series are told apart by ``series`` (or ``trial``), methods by ``method``; the x value is
    ``iteration`` when reported, else the step. Returns None before the first usable event.
    """
    rows = [r for step, m in events if (r := _row(step, m)) is not None]
    if not rows:
        return None
    metric = cost_key(events[-1][1]) or "cost_mean"
    methods = tuple(sorted({r[0] for r in rows}))
    xs = np.array(sorted({r[2] for r in rows}), float)
    table: dict[tuple[int, int], dict[float, tuple[float, float]]] = {}
    for method, series, x, value, phase in rows:
        table.setdefault((method, series), {})[x] = (value, phase)
    mean, std = np.full((2, len(methods), len(xs)), np.nan)
    phases, counts = np.full((len(methods), len(xs)), -1.0), np.zeros(len(methods), int)
    for mi, method in enumerate(methods):
        runs = [v for (m, _), v in table.items() if m == method]
        counts[mi] = len(runs)
        for xi, x in enumerate(xs):
            vals = [r[x] for r in runs if x in r]
            if vals:
                mean[mi, xi] = np.mean([v for v, _ in vals])
                std[mi, xi] = np.std([v for v, _ in vals])
                phases[mi, xi] = vals[-1][1]
    return Curve(xs, mean, std, phases, counts, methods, metric)


def _row(step: int, m: Mapping[str, Any]) -> tuple[int, int, float, float, float] | None:
    key = cost_key(m)
    if key is None or m[key] is None:
        return None
    series = m.get("series", m.get("trial", m.get("motion", m.get("task", 0))))
    x = m.get("iteration", step)
    return (int(m.get("method", 0) or 0), int(series or 0), float(x), float(m[key]),
            float(m.get("phase", -1) if m.get("phase") is not None else -1))


def curve_chart(curve: Curve, names: Sequence[str]) -> tuple[tuple[np.ndarray, ...],
                                                            tuple[uplot.Series, ...],
                                                            tuple[uplot.Band, ...]]:
    """UPlot data, series and bands of a learning curve.

    Per method three series (mean, mean + std, mean - std, the last two joined by a band),
    then one marker series per phase seen (the mean of the first method at that phase).

    Args:
        curve: the aggregated curve.
        names: display names of the methods, by index (missing ones print as numbers).
    """
    data: list[np.ndarray] = [curve.x]
    series: list[uplot.Series] = [uplot.Series(label="iteration")]
    bands: list[uplot.Band] = []
    for mi, method in enumerate(curve.methods):
        color = COLORS[mi % len(COLORS)]
        name = names[method] if method < len(names) else f"method {method}"
        label = f"{name} (n={curve.n_series[mi]})"
        std = np.nan_to_num(curve.std[mi])
        data += [curve.mean[mi], curve.mean[mi] + std, curve.mean[mi] - std]
        series += [uplot.Series(label=label, stroke=color, width=2),
                   uplot.Series(label="+std", stroke=color + "55", width=0.5),
                   uplot.Series(label="-std", stroke=color + "55", width=0.5)]
        base = len(data) - 2
        bands.append(uplot.Band(series=(base, base + 1), fill=color + "22"))
    for phase, color in ((0, "#ff7f0e"), (1, "#9467bd"), (2, "#7f7f7f")):
        on = curve.phase[0] == phase
        if on.any():
            data.append(np.where(on, curve.mean[0], np.nan))
            series.append(uplot.Series(label=PHASE_NAMES[phase], stroke=color, width=0,
                                       points=uplot.Series_Points(show=True, size=6,
                                                                  fill=color)))
    return tuple(data), tuple(series), tuple(bands)
