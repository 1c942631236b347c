"""The Learn tab: start and cancel learning runs, watch their curves live.

Runs go through :mod:`server.services.runs` (what ``POST /api/runs`` calls), so a run started
here is listed over REST and a run started over REST shows up here. The parameter inputs are the
experiment's config fields with the bounds declared next to them (:mod:`core.config`). Progress
arrives from :func:`server.services.runs.subscribe` on the dispatcher thread; it only marks the
chart dirty, and :meth:`LearnTab.flush` (the studio's ticker, a few times a second) redraws it:
the cost per iteration, mean +- std over series when there are several, phases of Algorithm 1 as
markers. For the liquid task the finished run's speed profiles (Fig. 35) are drawn at the
iterations the experiment kept.

Runs started here ask for policy replays (``replay_every``, :mod:`core.experiments.replay`):
the newest one of the run shown loops on the experiment's robot in the 3-D scene
(:class:`PolicyReplay`), and when the run is done its last policy stays there. The status line
shows the run's way through queued -> running -> done / failed / cancelled with the times, and
a table lists the latest runs with their status.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
import viser
from viser import uplot

from core.config import ConfigField
from core.errors import ApprenticeError
from core.experiments.replay import Replay
from core.io import Recording, Segment, segment_skeleton
from server.services import TERMINAL, Context, RunRow, RunUpdate, runs
from server.studio.charts import (
    COLORS,
    X_LINEAR,
    Y_AXES,
    axes,
    curve_chart,
    learning_curve,
    y_scale,
)
from server.studio.demonstration_picker import DemonstrationPicker
from server.studio.policy_replay import PolicyReplay
from server.studio.skeleton_view import SkeletonView

__all__ = ["LearnTab", "MAIN_FIELDS", "QUICK", "REPLAY_EVERY", "numeric_fields"]

MAIN_FIELDS: dict[str, tuple[str, ...]] = {  # config field paths, as make_config takes them
    "via-point": ("series", "learner.iterations", "learner.rollouts_per_iteration",
                  "learner.n_best", "learner.exploration_std", "seed"),
    "liquid": ("trials", "learner.iterations", "learner.n_best", "learner.exploration_std",
               "seed"),
    "humanoid": ("learner.iterations", "seed"),
    "kitchen": ("seed",),
}
QUICK: dict[str, dict[str, Any]] = {  # a demo-sized first run: seconds, not minutes
    "via-point": {"series": 2, "learner.iterations": 20, "learner.rollouts_per_iteration": 4,
                  "learner.n_best": 4},
    "liquid": {"trials": 1, "learner.iterations": 10},
}
METHOD_NAMES: dict[str, tuple[str, ...]] = {"via-point": ("pi2", "directed")}
NONE = "(no runs)"
REPLAY_EVERY = 5  # runs started here send their policy's joint path every 5th iteration
_TABLE_ROWS = 5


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
    """Run controls and the live learning curve.

    Args:
        server: the viser server (controls go into the active GUI container).
        ctx: the server's services.
        status: shows a one-line message.
    """

    def __init__(self, server: viser.ViserServer, ctx: Context,
                 status: Callable[[str], None]) -> None:
        self.server, self.ctx, self.status = server, ctx, status
        self.run_id: str | None = None
        self.events: list[tuple[int, dict[str, Any]]] = []
        self._dirty = threading.Event()
        self._lock = threading.Lock()
        gui = server.gui
        names = tuple(runs.experiments(ctx))
        self.experiment = gui.add_dropdown("Experiment", names, initial_value=names[0])
        self.demonstration = DemonstrationPicker(server, ctx, self._demonstration_picked, status)
        self.params_folder = gui.add_folder("Parameters")
        self.params: dict[str, viser.GuiNumberHandle] = {}
        buttons = gui.add_button_group("Run", ("Start", "Cancel"))
        self.run = gui.add_dropdown("Run", (NONE,), hint="newest first")
        self.run_status = gui.add_markdown("")
        self.runs_table = gui.add_markdown("")
        self.chart = gui.add_uplot(*self._empty("cost"), height=280, title="Learning curve",
                                   scales=X_LINEAR, axes=(Y_AXES[0], uplot.Axis(size=96)))
        self.profiles = gui.add_uplot(*self._empty("sigma_dot"), height=200, axes=Y_AXES,
                                      title="Speed profiles (Fig. 35)", visible=False,
                                      scales=X_LINEAR)
        self.replay = PolicyReplay(server)
        self.skeleton = SkeletonView(server)
        self.replay.add_follower(self.skeleton.pose)
        self._look_for: str | None = None  # a run started here: look at its robot once
        with gui.add_folder("Replay in 3-D"):
            self.replay_info = gui.add_markdown("No replay yet.")
            self.replay_play = gui.add_checkbox("Play", initial_value=True)
            self.replay_frame = gui.add_slider("Frame", min=0, max=1, step=1, initial_value=0)
            look = gui.add_button("Look at the robot")
        self.replay_play.on_update(lambda e: setattr(self.replay, "playing", e.target.value))
        self.replay_frame.on_update(self._scrub)
        look.on_click(lambda _: self.replay.look())
        self.replay.start()
        self.experiment.on_update(lambda _: self._build_params())
        buttons.on_click(lambda e: self._button(e.target.value))
        self.run.on_update(lambda _: self._follow(self._picked()))
        self._build_params()
        self._refresh_runs()
        self._unsubscribe = runs.subscribe(ctx, self._on_update)

    @staticmethod
    def _empty(label: str) -> tuple[tuple[np.ndarray, ...], tuple[uplot.Series, ...]]:
        return ((np.zeros(1), np.full(1, np.nan)), (uplot.Series(label="iteration"),
                                                    uplot.Series(label=label)))

    # -- public ------------------------------------------------------------------------------

    def start(self) -> RunRow | None:
        """Queue a run of the chosen experiment with the parameters shown."""
        config: dict[str, Any] = {k: h.value for k, h in self.params.items()}
        try:
            fields = runs.config_fields(self.ctx, self.experiment.value)
            paths = {f.path for f in fields}
            if "replay_every" in paths:
                config["replay_every"] = REPLAY_EVERY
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

    def sync(self) -> None:
        """Offer the library's recordings as demonstrations (the studio's ticker calls it)."""
        self.demonstration.sync()

    def close(self) -> None:
        """Stop listening to the runner and stop the replay."""
        self._unsubscribe()
        self.replay.stop()

    # -- internals ---------------------------------------------------------------------------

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
            elif update.run_id == self.run_id:
                self._dirty.set()
                if row is not None:
                    self.status(f"Run {row.id} ({row.experiment}): {row.status}.")
            return
        with self._lock:
            if update.run_id != self.run_id or update.event is None:
                return
            self.events.append((update.event.step, _without_replay(update.event.metrics)))
        if "replay" in update.event.metrics:
            self._show_replay(update.run_id, update.event.step, update.event.metrics)
        self._dirty.set()

    def _show_replay(self, run_id: str, step: int, metrics: Mapping[str, Any]) -> None:
        """Hand a progress report's replay to the 3-D scene and say what it shows."""
        try:
            replay = Replay.from_dict(metrics["replay"])
            self.replay.show(replay)
        except ApprenticeError as exc:
            self.replay_info.content = f"Replay of run {run_id} not shown: {exc}"
            return
        self.replay_frame.max = max(1, len(replay.t) - 1)
        self.replay_info.content = _replay_note(run_id, step, metrics, replay)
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
        self.runs_table.content = _runs_table(rows[:_TABLE_ROWS])

    def _picked(self) -> str | None:
        value = self.run.value
        return None if value == NONE else value.split(" ")[0]

    def _follow(self, run_id: str | None) -> None:
        if run_id is None:
            return
        stored = runs.events(self.ctx, run_id)
        events = [(e.step, _without_replay(e.metrics)) for e in stored]
        with self._lock:
            self.run_id, self.events = run_id, events
        last = next((e for e in reversed(stored) if "replay" in e.metrics), None)
        if last is not None:
            self._show_replay(run_id, last.step, last.metrics)
        elif self.replay.replay is not None:
            self.replay.clear()
            self.replay_info.content = f"Run {run_id} sent no replay."
        self._dirty.set()
        self.flush()

    def _draw(self, run_id: str, events: list[tuple[int, dict[str, Any]]]) -> None:
        row = runs.get_run(self.ctx, run_id)
        self.run_status.content = _status_line(row, len(events))
        curve = learning_curve(events)
        if curve is not None:
            data, series, bands = curve_chart(curve, METHOD_NAMES.get(row.experiment, ()))
            with self.server.atomic():
                self.chart.series, self.chart.bands = series, bands
                self.chart.scales = {**X_LINEAR, "y": y_scale(data[1:], _log_scale(curve))}
                self.chart.axes = axes("iteration", f"{curve.metric} (cost, dimensionless)")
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
            self.profiles.scales = {**X_LINEAR, "y": y_scale(list(arr[: len(iters)]))}
            self.profiles.axes = axes("sigma (normalised arc length)", "sigma_dot [1/s]")
            self.profiles.data = (sigma, *arr[: len(iters)])
            self.profiles.visible = True


def _log_scale(curve) -> bool:
    values = curve.mean[np.isfinite(curve.mean)]
    return bool(values.size and values.min() > 0 and values.max() / values.min() > 100)


def _label(row: RunRow) -> str:
    return f"{row.id} · {row.experiment}"


def _without_replay(metrics: Mapping[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in metrics.items() if k != "replay"}


def _clock(t: float | None) -> str:
    return time.strftime("%H:%M:%S", time.localtime(t)) if t is not None else "?"


def _stages(row: RunRow) -> str:
    """The run's way so far: queued hh:mm:ss -> running hh:mm:ss -> done hh:mm:ss (n s)."""
    parts = [f"queued {_clock(row.created_at)}"]
    if row.started_at is not None:
        parts.append(f"running {_clock(row.started_at)}")
    if row.status in TERMINAL:
        took = (f" ({row.finished_at - row.started_at:.1f} s)"
                if row.finished_at is not None and row.started_at is not None else "")
        parts.append(f"{row.status} {_clock(row.finished_at)}{took}")
    return " → ".join(parts)


def _runs_table(rows: list[RunRow]) -> str:
    if not rows:
        return ""
    lines = ["| run | experiment | status | since |", "|---|---|---|---|"]
    for r in rows:
        since = r.finished_at or r.started_at or r.created_at
        lines.append(f"| {r.id} | {r.experiment} | {r.status} | {_clock(since)} |")
    return "\n".join(lines)


def _replay_note(run_id: str, step: int, metrics: Mapping[str, Any], replay: Replay) -> str:
    where = (f"iteration {int(metrics['iteration'])}" if "iteration" in metrics
             else f"report {step}")
    for key in ("series", "trial", "motion"):
        if isinstance(metrics.get(key), int | float):
            where += f", {key} {int(metrics[key])}"
    return (f"Run **{run_id}**: the policy of {where} on the {replay.robot.replace('_', ' ')}, "
            f"{len(replay.t)} frames over {replay.duration:.2f} s.")


def _status_line(row: RunRow, n_events: int) -> str:
    text = (f"**{row.id}** {row.experiment}: **{row.status}**, {n_events} iterations reported"
            f"  \n{_stages(row)}")
    if row.error:
        text += f"  \n{row.error}"
    summary = (row.result or {}).get("summary")
    if row.status == "done" and isinstance(summary, dict):
        items = [f"{k} = {v:.4g}" for k, v in summary.items() if isinstance(v, int | float)][:4]
        text += "  \n" + ", ".join(items)
    return text
