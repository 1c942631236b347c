"""Comparison charts of learning runs: several runs and the series inside them on one plot.

Pure functions from :class:`~server.services.runs.MetricSeries` to uPlot arrays, as in Weights
& Biases: pick a metric and an x axis (iteration, rollouts, wall time), draw every series or
the mean per run and method (series resampled onto shared x values by linear interpolation
inside each series' own range, then averaged; an optional mean +- std band), smooth with an
exponential moving average (debiased, as W&B's "exponential moving average"). uPlot draws all
lines over one sorted x array; a line is NaN where it has no value there, and its y scale is
fixed from the finite values (:func:`server.studio.charts.y_scale`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from viser import uplot

from server.services.runs import MetricSeries
from server.studio.charts import COLORS, PHASE_NAMES, axes, finite_range, y_scale

__all__ = ["Line", "lines", "overlay_chart", "smooth", "metric_label", "x_label", "LINE_MODES",
           "metric_names", "OverlayChart"]

LINE_MODES = ("mean per run and method", "every series")
_X_LABELS = {"iteration": "iteration", "rollouts": "rollouts (trials run so far)",
             "wall time": "wall time since the run started [s]"}
_METRIC_LABELS = {
    "cost_mean": "cost (dimensionless)", "trial_cost": "mean trial cost (dimensionless)",
    "best_cost": "best cost so far (dimensionless)", "policy_cost": "policy cost "
    "(dimensionless)", "duration_s": "carrying time [s]", "spilled": "spilled (1 yes, 0 no)",
    "max_voltage": "peak motor voltage [V]", "delta_d": "Delta_d, joint error [rad^2]",
    "delta_zmp": "Delta_ZMP, ZMP error [m^2]", "reward": "reward (dimensionless)",
    "fell": "fell (1 yes, 0 no)", "accuracy": "accuracy (fraction of frames)",
}


def metric_label(metric: str) -> str:
    """A y axis title: the metric's name, its quantity and unit when known."""
    known = _METRIC_LABELS.get(metric)
    return f"{metric}: {known}" if known else metric


def x_label(axis: str) -> str:
    """An x axis title with its unit."""
    return _X_LABELS.get(axis, axis)


def metric_names(series: Sequence[MetricSeries]) -> list[str]:
    """Every metric some series reported, the usual cost first."""
    names = sorted({k for s in series for k in s.metrics})
    first = [k for k in ("cost_mean", "reward", "accuracy") if k in names]
    return first + [k for k in names if k not in first]


def smooth(y: np.ndarray, weight: float) -> np.ndarray:
    """Exponential moving average over the finite values of ``y``, debiased.

    s_k = w s_(k-1) + (1 - w) y_k from s_0 = 0, divided by 1 - w^n after n finite values;
    NaN entries stay NaN and do not count. ``weight`` 0 returns ``y`` unchanged.

    Args:
        y: (N,) values.
        weight: w in [0, 1).
    """
    y = np.asarray(y, float)
    if weight <= 0:
        return y.copy()
    out = np.full_like(y, np.nan)
    acc, n = 0.0, 0
    for i, v in enumerate(y):
        if np.isfinite(v):
            acc, n = weight * acc + (1 - weight) * v, n + 1
            out[i] = acc / (1 - weight ** n)
    return out


@dataclass(frozen=True)
class Line:
    """One drawn line: its x and y (sorted by x), its name, the number of series behind it.

    Attributes:
        name: ``run · method, series`` or ``run · method (n=3)``.
        x: (K,) values on the chosen axis.
        y: (K,) the metric (smoothed when asked); NaN where not reported.
        std: (K,) std over the series behind a mean line (zeros for one series).
        n: how many series the line stands for.
        phase: (K,) phase of Algorithm 1 (-1 unknown; -1 everywhere for a mean line).
    """

    name: str
    x: np.ndarray
    y: np.ndarray
    std: np.ndarray
    n: int
    phase: np.ndarray


def _own(s: MetricSeries, metric: str, axis: str) -> tuple[np.ndarray, np.ndarray,
                                                            np.ndarray] | None:
    if axis not in s.x or metric not in s.metrics:
        return None
    x, y = s.x[axis], s.metrics[metric]
    order = np.argsort(x, kind="stable")
    return x[order], y[order], s.phase[order]


def lines(series: Sequence[MetricSeries], metric: str, axis: str, mode: str,
          smoothing: float = 0.0) -> tuple[list[Line], list[str]]:
    """The lines of a comparison, and the runs that cannot be drawn on ``axis``.

    Args:
        series: the series of every run compared, the run shown first.
        metric: the metric drawn.
        axis: one of ``iteration``, ``rollouts``, ``wall time``.
        mode: one of :data:`LINE_MODES`.
        smoothing: EMA weight in [0, 1).
    """
    missing = sorted({s.run_id for s in series if axis not in s.x})
    out: list[Line] = []
    if mode == LINE_MODES[1]:
        for s in series:
            own = _own(s, metric, axis)
            if own is not None:
                x, y, phase = own
                out.append(Line(f"{s.run_id} · {s.name}", x, smooth(y, smoothing),
                                np.zeros(len(x)), 1, phase))
        return out, missing
    groups: dict[tuple[str, str], list[tuple[np.ndarray, np.ndarray, np.ndarray]]] = {}
    for s in series:
        own = _own(s, metric, axis)
        if own is not None:
            groups.setdefault((s.run_id, s.group), []).append(own)
    for (run_id, group), members in groups.items():
        x, mean, std = _mean(members)
        phase = members[0][2] if len(members) == 1 else np.full(len(x), -1.0)
        name = f"{run_id} · {group or 'mean'} (n={len(members)})"
        out.append(Line(name, x, smooth(mean, smoothing), std, len(members), phase))
    return out, missing


def _mean(members: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean and std over series resampled onto the union of their x values.

    A series counts at an x only inside its own x range (interpolated between its finite
    values, never extrapolated).
    """
    xs = np.unique(np.concatenate([m[0] for m in members]))
    table = np.full((len(members), len(xs)), np.nan)
    for i, (x, y, _) in enumerate(members):
        ok = np.isfinite(y)
        if ok.sum() == 0:
            continue
        inside = (xs >= x[ok].min()) & (xs <= x[ok].max())
        table[i, inside] = np.interp(xs[inside], x[ok], y[ok])
    counted = np.isfinite(table).sum(0)
    mean = np.full(len(xs), np.nan)
    std = np.zeros(len(xs))
    some = counted > 0
    mean[some] = np.nanmean(table[:, some], 0)
    std[some] = np.nanstd(table[:, some], 0)
    return xs, mean, std


@dataclass(frozen=True)
class OverlayChart:
    """What a uPlot chart of a comparison takes."""

    data: tuple[np.ndarray, ...]
    series: tuple[uplot.Series, ...]
    bands: tuple[uplot.Band, ...]
    scales: dict[str, uplot.Scale]
    axes: tuple[uplot.Axis, uplot.Axis]
    log: bool


def overlay_chart(drawn: Sequence[Line], metric: str, axis: str, band: bool = False,
                  phases: bool = True) -> OverlayChart:
    """UPlot arrays of lines on their shared, sorted x values.

    Args:
        drawn: the lines (:func:`lines`).
        metric: the metric (its axis title).
        axis: the x axis (its title).
        band: draw mean +- std as a band behind each mean line of several series.
        phases: mark the phases of Algorithm 1 on the first line that has them.
    """
    xs = (np.unique(np.concatenate([ln.x for ln in drawn])) if drawn else np.zeros(1))
    data: list[np.ndarray] = [xs]
    series: list[uplot.Series] = [uplot.Series(label=x_label(axis))]
    bands: list[uplot.Band] = []
    ys: list[np.ndarray] = []
    for i, ln in enumerate(drawn):
        color = COLORS[i % len(COLORS)]
        y = _on(xs, ln.x, ln.y)
        data.append(y)
        ys.append(y)
        series.append(uplot.Series(label=ln.name, stroke=color, width=2, spanGaps=True))
        if band and ln.n > 1:
            std = _on(xs, ln.x, ln.std)
            data += [y + std, y - std]
            ys += [y + std, y - std]
            series += [uplot.Series(label=f"{ln.name} + std", stroke=color + "55", width=0.5,
                                    spanGaps=True),
                       uplot.Series(label=f"{ln.name} - std", stroke=color + "55", width=0.5,
                                    spanGaps=True)]
            bands.append(uplot.Band(series=(len(data) - 2, len(data) - 1), fill=color + "22"))
    marked = next((ln for ln in drawn if (ln.phase >= 0).any()), None) if phases else None
    if marked is not None:
        y, phase = _on(xs, marked.x, marked.y), _on(xs, marked.x, marked.phase)
        for p, color in ((0, "#ff7f0e"), (1, "#9467bd"), (2, "#7f7f7f")):
            on = phase == p
            if on.any():
                data.append(np.where(on, y, np.nan))
                series.append(uplot.Series(label=PHASE_NAMES[p], stroke=color, width=0,
                                           points=uplot.Series_Points(show=True, size=6,
                                                                      fill=color)))
    log = _log(ys)
    # a fixed x range too: left automatic, uPlot kept the last chart's (a rollouts axis of
    # 40 stayed on when an iteration axis of 6 followed it)
    lo, hi = finite_range([xs], pad=0.0)
    scales = {"x": uplot.Scale(time=False, auto=False,
                               range=(lo, hi) if hi > lo else (lo - 0.5, hi + 0.5)),
              "y": y_scale(ys, log)}
    return OverlayChart(tuple(data), tuple(series), tuple(bands), scales,
                        axes(x_label(axis), metric_label(metric) + (" (log)" if log else ""),
                             y_size=100),
                        log)


def _on(xs: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``y`` placed on the shared x values ``xs`` (NaN where the line has no sample)."""
    out = np.full(len(xs), np.nan)
    out[np.searchsorted(xs, x)] = y
    return out


def _log(ys: Sequence[np.ndarray]) -> bool:
    values = np.concatenate([y[np.isfinite(y)] for y in ys]) if ys else np.zeros(0)
    return bool(values.size and values.min() > 0 and values.max() / values.min() > 100)
