"""The Learn tab: start and cancel learning runs, compare their curves live, as W&B does.

Runs go through :mod:`server.services.runs` (what ``POST /api/runs`` calls), so a run started
here is listed over REST and a run started over REST shows up here, with its replays (the
service asks every run for them). The parameter inputs are the experiment's config fields with
the bounds declared next to them (:mod:`core.config`).

The runs table lists the latest runs with their status, timing and main config. The chart
draws the shown run and the runs added to the comparison, one line per method (the mean over
its series) or one per series (seed, trial, humanoid motion), of the metric and against the x
axis picked (iteration, rollouts, wall time), smoothed when asked (:mod:`run_charts`).
Progress arrives from :func:`server.services.runs.subscribe` on the dispatcher thread; it only
marks the chart dirty, and :meth:`LearnTab.flush` (the studio's ticker, a few times a second)
redraws it. For the liquid task the finished run's speed profiles (Fig. 35) are drawn at the
iterations the experiment kept.

The newest replay of the run shown loops on the experiment's robot in the 3-D scene
(:class:`PolicyReplay`); a run without one clears the scene and says so.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import viser
from viser import uplot

from core.config import ConfigField
from core.errors import ApprenticeError
from core.experiments.replay import Replay
from core.io import Recording, Segment, segment_skeleton
from server.services import TERMINAL, Context, RunEvent, RunRow, RunUpdate, runs
from server.services.runs import MetricSeries
from server.studio.charts import COLORS, X_LINEAR, Y_AXES, axes, y_scale
from server.studio.demonstration_picker import DemonstrationPicker
from server.studio.policy_replay import PolicyReplay
from server.studio.run_charts import LINE_MODES, lines, metric_names, overlay_chart
from server.studio.runs_table import MAIN_FIELDS, replay_note, runs_table, status_line
from server.studio.skeleton_view import SkeletonView

__all__ = ["LearnTab", "MAIN_FIELDS", "QUICK", "numeric_fields"]

QUICK: dict[str, dict[str, Any]] = {  # a demo-sized first run: seconds, not minutes
    "via-point": {"series": 2, "learner.iterations": 20, "learner.rollouts_per_iteration": 4,
                  "learner.n_best": 4},
    "liquid": {"trials": 1, "learner.iterations": 10},
}
NONE = "(no runs)"
_TABLE_ROWS = 8
_SMOOTHING_MAX = 0.95


def numeric_fields(fields: list[ConfigField], experiment: str) -> list[ConfigField]:
    """The config fields shown as inputs: the experiment's main ones, else the first six."""
    numeric = {f.path: f for f in fields if f.kind in ("int", "float")}
    main = [numeric[k] for k in MAIN_FIELDS.get(experiment, ()) if k in numeric]
    return main or list(numeric.values())[:6]


def _input_range(f: ConfigField) -> tuple[float | None, float | None]:
    lo = f.bounds.ge if f.bounds.ge is not None else f.bounds.gt
    hi = f.bounds.le if f.bounds.le is not None else f.bounds.lt
    return lo, hi


class LearnTab:
    """Run controls, the runs table and the comparison chart of learning curves.

    Args:
        server: the viser server (controls go into the active GUI container).
        ctx: the server's services.
        status: shows a one-line message.
    """

    def __init__(self, server: viser.ViserServer, ctx: Context,
                 status: Callable[[str], None]) -> None:
        self.server, self.ctx, self.status = server, ctx, status
        self.run_id: str | None = None
        self.events: list[RunEvent] = []
        self.compared: list[str] = []  # runs overlaid on the shown one, in the order added
        self._finished: dict[str, list[MetricSeries]] = {}  # series of terminal runs
        self._dirty = threading.Event()
        self._lock = threading.Lock()
        gui = server.gui
        names = tuple(runs.experiments(ctx))
        self.run = gui.add_dropdown("Run", (NONE,), hint="the run shown, newest first")
        self.run_status = gui.add_markdown("")
        empty = ((np.zeros(1), np.full(1, np.nan)),
                 (uplot.Series(label="iteration"), uplot.Series(label="cost")))
        self.chart = gui.add_uplot(*empty, height=380, title="Learning curves",
                                   scales=X_LINEAR, axes=(Y_AXES[0], uplot.Axis(size=96)))
        self.chart_note = gui.add_markdown("")
        with gui.add_folder("Chart"):
            compare = gui.add_button_group("Compare", ("Add shown run", "Clear"))
            self.compare_text = gui.add_text(
                "Compared runs", "", hint="run ids drawn with the shown run, separated by "
                                          "spaces or commas")
            self.metric = gui.add_dropdown("Metric", ("cost_mean",), initial_value="cost_mean")
            self.x_axis = gui.add_dropdown("X axis", runs.X_AXES, initial_value="iteration")
            self.mode = gui.add_dropdown("Lines", LINE_MODES, initial_value=LINE_MODES[0])
            self.smoothing = gui.add_slider("Smoothing", min=0.0, max=_SMOOTHING_MAX, step=0.05,
                                            initial_value=0.0, hint="exponential moving "
                                            "average weight (0: raw)")
            self.band = gui.add_checkbox("Std band", initial_value=False,
                                         hint="mean +- std over the series of a method")
        with gui.add_folder("Runs"):
            self.runs_table = gui.add_markdown("")
        with gui.add_folder("New run"):
            self.experiment = gui.add_dropdown("Experiment", names, initial_value=names[0])
            self.demonstration = DemonstrationPicker(server, ctx, self._demonstration_picked,
                                                     status)
            self.params_folder = gui.add_folder("Parameters")
            self.params: dict[str, viser.GuiNumberHandle] = {}
            buttons = gui.add_button_group("Run", ("Start", "Cancel"))
        self.profiles = gui.add_uplot(*empty, height=260, axes=Y_AXES,
                                      title="Speed profiles (Fig. 35)", visible=False,
                                      scales=X_LINEAR)
        self.replay = PolicyReplay(server)
        self.skeleton = SkeletonView(server)
        self.replay.add_follower(self.skeleton.pose)
        self._look_for: str | None = None  # a run started here: look at its robot once
        with gui.add_folder("Replay in 3-D"):
            self.replay_info = gui.add_markdown("No replay yet.")
            self.replay_play = gui.add_checkbox("Play", initial_value=True)
            self.replay_shown = gui.add_checkbox(
                "Show in 3-D", initial_value=True,
                hint="the replay's robot and the demonstration stand in their own scene "
                     "nodes (/replay, /demonstration) beside the recording")
            self.replay_frame = gui.add_slider("Frame", min=0, max=1, step=1, initial_value=0)
            look = gui.add_button("Look at the robot")
        self.replay_play.on_update(lambda e: setattr(self.replay, "playing", e.target.value))
        self.replay_frame.on_update(self._scrub)
        self.replay_shown.on_update(lambda e: self._show_bays(e.target.value))
        look.on_click(lambda _: self.replay.look())
        self.replay.start()
        self.experiment.on_update(lambda _: self._build_params())
        buttons.on_click(lambda e: self._button(e.target.value))
        compare.on_click(lambda e: self._compare(e.target.value))
        for control in (self.compare_text, self.metric, self.x_axis, self.mode,
                        self.smoothing, self.band):
            control.on_update(lambda _: self._redraw())
        self.run.on_update(lambda _: self._follow(self._picked()))
        self._build_params()
        self._refresh_runs()
        self._unsubscribe = runs.subscribe(ctx, self._on_update)

    # -- public ------------------------------------------------------------------------------

    def start(self) -> RunRow | None:
        """Queue a run of the chosen experiment with the parameters shown."""
        config: dict[str, Any] = {k: h.value for k, h in self.params.items()}
        try:
            paths = {f.path for f in runs.config_fields(self.ctx, self.experiment.value)}
            demo = self.demonstration.value()
            if demo is not None and "demonstration.recording" in paths:
                config["demonstration"] = demo
            row = runs.start(self.ctx, self.experiment.value, config)
        except ApprenticeError as exc:
            self.status(f"Run not started: {exc}")
            return None
        self._look_for = row.id
        self.status(f"Run {row.id} ({row.experiment}) queued.")
        self._refresh_runs()
        self.run.value = _label(row)
        return row

    def compare(self, run_ids: list[str]) -> None:
        """Overlay these runs on the shown one (unknown ids are named in the chart's note)."""
        self.compare_text.value = " ".join(run_ids)
        self._redraw()

    def flush(self) -> None:
        """Redraw the chart if progress arrived since the last redraw."""
        if not self._dirty.is_set():
            return
        self._dirty.clear()
        with self._lock:
            events = list(self.events)
            run_id = self.run_id
        if run_id is not None:
            self._draw(run_id, events)

    def sync(self) -> None:
        """Offer the library's recordings as demonstrations (the studio's ticker calls it)."""
        self.demonstration.sync()

    def close(self) -> None:
        """Stop listening to the runner and stop the replay."""
        self._unsubscribe()
        self.replay.stop()

    # -- internals ---------------------------------------------------------------------------

    def _button(self, which: str) -> None:
        if which == "Start":
            self.start()
        else:
            self.cancel()

    def cancel(self) -> None:
        """Cancel the run shown."""
        if self.run_id is not None:
            row = runs.cancel(self.ctx, self.run_id)
            self.status(f"Run {row.id}: {row.status}.")

    def _compare(self, which: str) -> None:
        ids = self._compared_ids()
        if which == "Clear":
            ids = []
        elif self.run_id is not None and self.run_id not in ids:
            ids.append(self.run_id)
        self.compare(ids)

    def _compared_ids(self) -> list[str]:
        text = str(self.compare_text.value).replace(",", " ")
        return list(dict.fromkeys(t for t in text.split() if t))

    def _redraw(self) -> None:
        self._dirty.set()
        self.flush()

    def _build_params(self) -> None:
        for handle in self.params.values():
            handle.remove()
        self.params = {}
        experiment = self.experiment.value
        try:
            fields = numeric_fields(runs.config_fields(self.ctx, experiment), experiment)
        except ApprenticeError as exc:
            self.status(str(exc))
            return
        takes_demo = any(f.path == "demonstration.recording"
                         for f in runs.config_fields(self.ctx, experiment))
        self.demonstration.folder.visible = takes_demo
        with self.params_folder:
            for f in fields:
                value = QUICK.get(experiment, {}).get(f.path, f.default)
                lo, hi = _input_range(f)
                step = 1 if f.kind == "int" else 0.01
                self.params[f.path] = self.server.gui.add_number(
                    f.path, value, min=lo, max=hi, step=step, hint=f.bounds.doc or None)

    def _demonstration_picked(self, rec: Recording | None, seg: Segment | None) -> None:
        """Show the picked demonstration's skeleton beside the robot (None: built-in)."""
        if rec is None or seg is None or rec.skeleton is None:
            self.skeleton.clear()
            self.replay.solo_duration = 0.0
            return
        try:
            stream = segment_skeleton(rec, seg)
        except ApprenticeError as exc:
            self.skeleton.clear()
            self.status(f"The segment's skeleton is not shown: {exc}")
            return
        self.skeleton.show(stream)
        self.replay.solo_duration = self.skeleton.duration

    def _on_update(self, update: RunUpdate) -> None:
        if update.kind == "status":
            self._refresh_runs()
            row = update.run
            idle = self.run_id is None or self._terminal(self.run_id)
            if row is not None and row.id != self.run_id and row.status == "running" and idle:
                self.run.value = _label(row)  # follow a run started elsewhere (REST)
            elif update.run_id == self.run_id or update.run_id in self._compared_ids():
                self._dirty.set()
                if row is not None and update.run_id == self.run_id:
                    self.status(f"Run {row.id} ({row.experiment}): {row.status}.")
            return
        event = update.event
        if event is None:
            return
        if update.run_id in self._compared_ids():
            self._dirty.set()
        with self._lock:
            if update.run_id != self.run_id:
                return
            self.events.append(_without_replay(event))
        if "replay" in event.metrics:
            self._show_replay(update.run_id, event.step, event.metrics)
        self._dirty.set()

    def _show_bays(self, visible: bool) -> None:
        """Show or hide the replay's robot and the demonstrated skeleton."""
        self.replay.set_visible(visible)
        self.skeleton.set_visible(visible)

    def _show_replay(self, run_id: str, step: int, metrics: Mapping[str, Any]) -> None:
        """Hand a progress report's replay to the 3-D scene and say what it shows."""
        try:
            replay = Replay.from_dict(metrics["replay"])
            self.replay.show(replay)
        except ApprenticeError as exc:
            self.replay.clear()
            self.replay_info.content = f"Replay of run {run_id} not shown: {exc}"
            return
        self.replay_frame.max = max(1, len(replay.t) - 1)
        self.replay_info.content = replay_note(run_id, step, metrics, replay)
        if self._look_for == run_id:
            self._look_for = None
            self.replay.look()

    def _scrub(self, event: viser.GuiEvent) -> None:
        """A frame picked on the slider (by a person, not by the code) pauses the replay."""
        if event.client is None or self.replay.replay is None:
            return
        self.replay_play.value = False
        self.replay.show_frame(min(int(event.target.value), len(self.replay.replay.t) - 1))

    def _terminal(self, run_id: str) -> bool:
        return runs.get_run(self.ctx, run_id).status in TERMINAL

    def _refresh_runs(self) -> None:
        rows = runs.list_runs(self.ctx, limit=30)
        labels = tuple(_label(r) for r in rows) or (NONE,)
        if tuple(self.run.options) != labels:
            self.run.options = labels
        self.runs_table.content = runs_table(rows[:_TABLE_ROWS], self._compared_ids())

    def _picked(self) -> str | None:
        value = self.run.value
        return None if value == NONE else value.split(" ")[0]

    def _follow(self, run_id: str | None) -> None:
        if run_id is None:
            return
        stored = runs.events(self.ctx, run_id)
        with self._lock:
            self.run_id, self.events = run_id, [_without_replay(e) for e in stored]
        last = next((e for e in reversed(stored) if "replay" in e.metrics), None)
        if last is not None:
            self._show_replay(run_id, last.step, last.metrics)
        else:  # never leave another run's replay (or its words) up
            self.replay.clear()
            self.replay_info.content = (f"Run {run_id} sent no replay yet." if not
                                        self._terminal(run_id) else
                                        f"Run {run_id} sent no replay.")
        self._redraw()

    def _series_of(self, run_id: str) -> list[MetricSeries]:
        """A compared run's series (kept once the run has finished: they no longer change)."""
        if run_id in self._finished:
            return self._finished[run_id]
        found = runs.series(self.ctx, run_id)
        if runs.get_run(self.ctx, run_id).status in TERMINAL:
            self._finished[run_id] = found
        return found

    def _draw(self, run_id: str, events: list[RunEvent]) -> None:
        row = runs.get_run(self.ctx, run_id)
        self.run_status.content = status_line(row, len(events))
        shown = runs.run_series(row, events)
        unknown = []
        for other in self._compared_ids():
            if other == run_id:
                continue
            try:
                shown += self._series_of(other)
            except ApprenticeError:
                unknown.append(other)
        self._draw_chart(row, shown, unknown)
        self._draw_profiles(row)

    def _draw_chart(self, row: RunRow, shown: list[MetricSeries], unknown: list[str]) -> None:
        names = tuple(metric_names(shown)) or ("cost_mean",)
        if tuple(self.metric.options) != names:
            self.metric.options = names  # keeps the value when it is still offered
        metric, axis = self.metric.value, self.x_axis.value
        drawn, missing = lines(shown, metric, axis, self.mode.value, float(self.smoothing.value))
        chart = overlay_chart(drawn, metric, axis, band=bool(self.band.value))
        notes = []
        if missing:
            notes.append(f"Not drawn against {axis} (not reported): {', '.join(missing)}.")
        if unknown:
            notes.append(f"No such run: {', '.join(unknown)}.")
        runs_drawn = sorted({s.run_id for s in shown})
        with self.server.atomic():
            self.chart.series, self.chart.bands = chart.series, chart.bands
            self.chart.scales, self.chart.axes = chart.scales, chart.axes
            self.chart.title = (f"{metric} of {', '.join(runs_drawn)}" if len(runs_drawn) > 1
                                else f"{metric} ({row.experiment} {row.id})")
            self.chart.data = chart.data
            self.chart_note.content = " ".join(notes)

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
            self.profiles.scales = {**X_LINEAR, "y": y_scale(list(arr[: len(iters)]))}
            self.profiles.axes = axes("sigma (normalised arc length)", "sigma_dot [1/s]")
            self.profiles.data = (sigma, *arr[: len(iters)])
            self.profiles.visible = True


def _label(row: RunRow) -> str:
    return f"{row.id} · {row.experiment}"


def _without_replay(event: RunEvent) -> RunEvent:
    """The event without its replay (the chart needs numbers; replays are large)."""
    if "replay" not in event.metrics:
        return event
    metrics = {k: v for k, v in event.metrics.items() if k != "replay"}
    return RunEvent(event.run_id, event.seq, event.step, metrics, event.created_at)
