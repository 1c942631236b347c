"""The Learn tab: start and cancel learning runs, watch their curves live.

Runs go through the server's :class:`JobRunner` (the one ``POST /api/runs`` uses), so a run
started here is listed over REST and a run started over REST shows up here. Progress arrives
from :meth:`JobRunner.subscribe` on the dispatcher thread; it only marks the chart dirty, and
:meth:`LearnTab.flush` (the studio's ticker, a few times a second) redraws it: the cost per
iteration, mean +- std over series when there are several, phases of Algorithm 1 as markers.
For the liquid task the finished run's speed profiles (Fig. 35) are drawn at the iterations
the experiment kept.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from typing import Any

import numpy as np
import viser
from viser import uplot

from core.errors import ApprenticeError
from core.experiments.registry import config_fields, load_experiment
from server.jobs import TERMINAL, JobRunner, RunUpdate
from server.store import RunRow
from server.studio.charts import COLORS, X_LINEAR, Y_AXES, curve_chart, learning_curve

__all__ = ["LearnTab", "MAIN_FIELDS", "QUICK"]

MAIN_FIELDS: dict[str, tuple[str, ...]] = {
    "via-point": ("series", "iterations", "rollouts_per_iteration", "n_best", "exploration_std",
                  "seed"),
    "liquid": ("trials", "iterations", "n_best", "exploration_std", "seed"),
    "humanoid": ("iterations", "seed"),
    "kitchen": ("seed",),
}
QUICK: dict[str, dict[str, Any]] = {  # a demo-sized first run: seconds, not minutes
    "via-point": {"series": 2, "iterations": 20, "rollouts_per_iteration": 4, "n_best": 4},
    "liquid": {"trials": 1, "iterations": 10},
}
METHOD_NAMES: dict[str, tuple[str, ...]] = {"via-point": ("pi2", "directed")}
NONE = "(no runs)"


def _numeric_fields(config_type: type, experiment: str) -> dict[str, Any]:
    fields = {k: d for k, (_, d) in config_fields(config_type).items()
              if isinstance(d, int | float) and not isinstance(d, bool)}
    main = [k for k in MAIN_FIELDS.get(experiment, ()) if k in fields]
    keys = main or list(fields)[:6]
    return {k: QUICK.get(experiment, {}).get(k, fields[k]) for k in keys}


class LearnTab:
    """Run controls and the live learning curve.

    Args:
        server: the viser server (controls go into the active GUI container).
        runner: the server's job runner.
        status: shows a one-line message.
    """

    def __init__(self, server: viser.ViserServer, runner: JobRunner,
                 status: Callable[[str], None]) -> None:
        self.server, self.runner, self.status = server, runner, status
        self.run_id: str | None = None
        self.events: list[tuple[int, dict[str, Any]]] = []
        self._dirty = threading.Event()
        self._lock = threading.Lock()
        gui = server.gui
        names = tuple(runner.experiments)
        self.experiment = gui.add_dropdown("Experiment", names, initial_value=names[0])
        self.params_folder = gui.add_folder("Parameters")
        self.params: dict[str, viser.GuiNumberHandle] = {}
        buttons = gui.add_button_group("Run", ("Start", "Cancel"))
        self.run = gui.add_dropdown("Run", (NONE,), hint="newest first")
        self.run_status = gui.add_markdown("")
        self.chart = gui.add_uplot(*self._empty("cost"), height=280, title="Learning curve",
                                   scales=X_LINEAR, axes=(Y_AXES[0], uplot.Axis(size=96)))
        self.profiles = gui.add_uplot(*self._empty("sigma_dot"), height=200, axes=Y_AXES,
                                      title="Speed profiles (Fig. 35)", visible=False,
                                      scales=X_LINEAR)
        self.experiment.on_update(lambda _: self._build_params())
        buttons.on_click(lambda e: self.start() if e.target.value == "Start" else self.cancel())
        self.run.on_update(lambda _: self._follow(self._picked()))
        self._build_params()
        self._refresh_runs()
        self._unsubscribe = runner.subscribe(self._on_update)

    @staticmethod
    def _empty(label: str) -> tuple[tuple[np.ndarray, ...], tuple[uplot.Series, ...]]:
        return ((np.zeros(1), np.full(1, np.nan)), (uplot.Series(label="iteration"),
                                                    uplot.Series(label=label)))

    # -- public ------------------------------------------------------------------------------

    def start(self) -> RunRow | None:
        """Queue a run of the chosen experiment with the parameters shown."""
        config = {k: h.value for k, h in self.params.items()}
        try:
            row = self.runner.submit(self.experiment.value, config)
        except ApprenticeError as exc:
            self.status(f"Run not started: {exc}")
            return None
        self.status(f"Run {row.id} ({row.experiment}) queued.")
        self._refresh_runs()
        self.run.value = _label(row)
        return row

    def cancel(self) -> None:
        """Cancel the run shown."""
        if self.run_id is not None:
            row = self.runner.cancel(self.run_id)
            self.status(f"Run {row.id}: {row.status}.")

    def flush(self) -> None:
        """Redraw the curve if progress arrived since the last redraw."""
        if not self._dirty.is_set():
            return
        self._dirty.clear()
        with self._lock:
            events = list(self.events)
            run_id = self.run_id
        if run_id is not None:
            self._draw(run_id, events)

    def close(self) -> None:
        """Stop listening to the runner."""
        self._unsubscribe()

    # -- internals ---------------------------------------------------------------------------

    def _build_params(self) -> None:
        for handle in self.params.values():
            handle.remove()
        self.params = {}
        try:
            exp = load_experiment(self.experiment.value, self.runner.experiments)
        except ApprenticeError as exc:
            self.status(str(exc))
            return
        with self.params_folder:
            for key, value in _numeric_fields(exp.config_type, self.experiment.value).items():
                step = 1 if isinstance(value, int) else 0.01
                self.params[key] = self.server.gui.add_number(key, value, step=step)

    def _on_update(self, update: RunUpdate) -> None:
        if update.kind == "status":
            self._refresh_runs()
            row = update.run
            idle = self.run_id is None or self._terminal(self.run_id)
            if row is not None and row.id != self.run_id and row.status == "running" and idle:
                self.run.value = _label(row)  # follow a run started elsewhere (REST)
            elif update.run_id == self.run_id:
                self._dirty.set()
                if row is not None and row.status in TERMINAL:
                    self.status(f"Run {row.id} ({row.experiment}): {row.status}.")
            return
        with self._lock:
            if update.run_id != self.run_id or update.event is None:
                return
            self.events.append((update.event.step, update.event.metrics))
        self._dirty.set()

    def _terminal(self, run_id: str) -> bool:
        return self.runner.store.get_run(run_id).status in TERMINAL

    def _refresh_runs(self) -> None:
        rows = self.runner.store.list_runs(limit=30)
        labels = tuple(_label(r) for r in rows) or (NONE,)
        if tuple(self.run.options) != labels:
            self.run.options = labels

    def _picked(self) -> str | None:
        value = self.run.value
        return None if value == NONE else value.split(" ")[0]

    def _follow(self, run_id: str | None) -> None:
        if run_id is None:
            return
        events = [(e.step, e.metrics) for e in self.runner.store.run_events(run_id)]
        with self._lock:
            self.run_id, self.events = run_id, events
        self._dirty.set()
        self.flush()

    def _draw(self, run_id: str, events: list[tuple[int, dict[str, Any]]]) -> None:
        row = self.runner.store.get_run(run_id)
        self.run_status.content = _status_line(row, len(events))
        curve = learning_curve(events)
        if curve is not None:
            data, series, bands = curve_chart(curve, METHOD_NAMES.get(row.experiment, ()))
            with self.server.atomic():
                self.chart.series, self.chart.bands = series, bands
                log = {"y": uplot.Scale(distr=3)} if _log_scale(curve) else {}
                self.chart.scales = {**X_LINEAR, **log}
                self.chart.title = f"Learning curve: {curve.metric} ({row.experiment})"
                self.chart.data = data
        self._draw_profiles(row)

    def _draw_profiles(self, row: RunRow) -> None:
        result = row.result or {}
        profiles = result.get("profiles")
        if row.status != "done" or not profiles:
            self.profiles.visible = False
            return
        sigma = np.asarray(result["profile_sigma"], float)
        arr = np.asarray(profiles, float).reshape(-1, len(sigma))
        iters = list(result.get("profile_iterations", range(len(arr))))
        series = [uplot.Series(label="sigma")] + [
            uplot.Series(label=f"it. {it}", stroke=COLORS[i % len(COLORS)], width=1.5)
            for i, it in enumerate(iters[: len(arr)])]
        with self.server.atomic():
            self.profiles.series = tuple(series)
            self.profiles.scales = X_LINEAR
            self.profiles.data = (sigma, *arr[: len(iters)])
            self.profiles.visible = True


def _log_scale(curve) -> bool:
    values = curve.mean[np.isfinite(curve.mean)]
    return bool(values.size and values.min() > 0 and values.max() / values.min() > 100)


def _label(row: RunRow) -> str:
    return f"{row.id} · {row.experiment}"


def _status_line(row: RunRow, n_events: int) -> str:
    text = f"**{row.id}** {row.experiment}: **{row.status}**, {n_events} iterations reported"
    if row.error:
        text += f"  \n{row.error}"
    summary = (row.result or {}).get("summary")
    if row.status == "done" and isinstance(summary, dict):
        items = [f"{k} = {v:.4g}" for k, v in summary.items() if isinstance(v, int | float)][:4]
        text += "  \n" + ", ".join(items)
    return text
