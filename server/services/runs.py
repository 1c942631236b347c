"""Use cases of learning runs: start, cancel, list, follow, compare; each experiment's config.

A run that would read "the embedded set" (an empty ``recordings_dir``) reads the server's
library folder, and waits for the server's first-start build of it with progress reports
(:func:`start`). Every run that can replay its policy in 3-D does so, wherever it was
started: ``start`` asks for a replay every :data:`REPLAY_EVERY` iterations unless the config
names ``replay_every`` (0 switches it off). :func:`series` splits a run's progress into its
learning series (one per method and seed, per trial, per motion), each with the x axes it can
be drawn on (iteration, rollouts, wall time) and every numeric metric it reported: what a
comparison of runs draws.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from core.config import ConfigField, config_schema, config_to_dict, flat_fields, make_config
from core.config.types import field_bounds
from core.errors import InvalidData, InvalidParameter, NotFound
from core.experiments.demonstration import Demonstration
from core.experiments.registry import LoadedExperiment, load_experiment
from server.runs import Listener, check_run_status
from server.services import data
from server.services.context import Context
from server.store import RunEvent, RunRow

__all__ = ["start", "check_server_paths", "cancel", "list_runs", "get_run", "events",
           "event_summary", "subscribe", "experiments", "config_fields", "config_schemas",
           "series", "run_series", "MetricSeries", "X_AXES", "REPLAY_EVERY"]

REPLAY_EVERY = 5
"""Runs send their policy's replay every 5th iteration unless their config says otherwise."""
X_AXES = ("iteration", "rollouts", "wall time")
"""What a learning curve can be drawn against: the iteration, the rollouts run so far (the
claims of Algorithm 1 are in rollouts), the seconds since the run started."""
_BOOKKEEPING = ("method", "series", "trial", "motion", "task", "iteration", "rollouts", "phase")


def start(ctx: Context, experiment: str, config: Mapping[str, Any] | None = None) -> RunRow:
    """Validate a run's config and queue the run; it starts when a worker is free.

    A ``demonstration: {recording, start, end}`` names a recording of the library: its folder
    is filled in here, and the experiment's ``check_demonstration`` is run on it first, so a
    segment without the data the experiment needs is refused before anything is queued.

    Args:
        ctx: the server.
        experiment: the experiment's name.
        config: config fields, nested (``{"ilc": {"eta": 0.1}}``) or dotted (``"ilc.eta"``).

    A config field naming a folder on the server (``recordings_dir``, any ``*_dir``) must lie
    inside the library's roots (the embedded recordings and the uploads), so a run cannot be
    pointed at any other path of the machine.

    Raises:
        InvalidParameter: an unknown experiment, or a bad config field (the message names
            its path and its bound), a demonstration path given by the client, a folder
            outside the library, or more rollouts than the run budget allows.
        NotFound: the demonstration's recording does not exist.
        InvalidData: the demonstration lacks the data the experiment needs.
        QueueFull: too many runs are waiting.
    """
    try:
        exp = load_experiment(experiment, ctx.runner.experiments)
    except NotFound as exc:  # an unknown experiment is a bad request body, not a missing URL
        raise InvalidParameter(str(exc)) from exc
    given = dict(config or {})
    cfg = make_config(exp.config_type, given)
    if hasattr(cfg, "replay_every") and "replay_every" not in given:
        cfg = dataclasses.replace(cfg, replay_every=REPLAY_EVERY)
    cfg = _on_the_library(ctx, cfg, given)
    cfg = make_config(exp.config_type, check_server_paths(ctx, config_to_dict(cfg)))
    demo = getattr(cfg, "demonstration", None)
    if isinstance(demo, Demonstration) and demo.given:
        cfg = _with_demonstration(ctx, exp, cfg, demo)
    return ctx.runner.submit(experiment, config_to_dict(cfg))


def _on_the_library(ctx: Context, cfg: Any, given: Mapping[str, Any]) -> Any:
    """A config reading "the embedded set" reads the server's library folder, not its own.

    An empty ``recordings_dir`` would make the experiment build the data set again in a
    folder of its own; it is pointed at the library's embedded folder instead, and while the
    server's first-start build still writes it, the run waits for it (``data_wait_s``, unless
    given) and reports the build's progress.
    """
    if getattr(cfg, "recordings_dir", None) != "":
        return cfg
    cfg = dataclasses.replace(cfg, recordings_dir=str(ctx.library.embedded.resolve()))
    flat = {k.split(".")[-1] for k in given}
    building = data.build_progress(ctx).status in ("idle", "building")
    if hasattr(cfg, "data_wait_s") and "data_wait_s" not in flat and building:
        wait = next(f for f in dataclasses.fields(cfg) if f.name == "data_wait_s")
        cfg = dataclasses.replace(cfg, data_wait_s=float(field_bounds(wait).le or 0.0))
    return cfg


def check_server_paths(ctx: Context, config: Mapping[str, Any], where: str = ""
                       ) -> dict[str, Any]:
    """Refuse a ``*_dir`` field of a (nested) config that names a folder outside the library.

    Returns:
        The config with each such folder resolved (absolute, no symlink, no ``..``), so that
        the worker reads the folder that was checked whatever its working directory.

    Raises:
        InvalidParameter: naming the field, the folder and the roots allowed.
    """
    roots = [ctx.library.embedded.resolve(), ctx.library.uploads.resolve()]
    out: dict[str, Any] = {}
    for key, value in config.items():
        name = f"{where}{key}"
        if isinstance(value, Mapping):
            value = check_server_paths(ctx, value, f"{name}.")
        elif key.endswith("_dir") and isinstance(value, str) and value:
            folder = Path(value).expanduser().resolve()
            if not any(folder == r or folder.is_relative_to(r) for r in roots):
                raise InvalidParameter(
                    f"{name}={value!r} is outside the library; a run reads recordings from "
                    f"{' or '.join(str(r) for r in roots)} (or '' for the embedded set)")
            value = str(folder)
        out[key] = value
    return out


def _with_demonstration(ctx: Context, exp: LoadedExperiment, cfg: Any,
                        demo: Demonstration) -> Any:
    """The config with the demonstration's folder filled in, after the experiment's check."""
    if demo.path:
        raise InvalidParameter("demonstration.path is set by the server from "
                               "demonstration.recording; give the recording's id only")
    rec = ctx.library.get(demo.recording)  # NotFound: 404
    end = demo.end or rec.frame_count
    if not demo.start < end <= rec.frame_count:
        raise InvalidData(f"demonstration [{demo.start}, {end}) must lie inside recording "
                          f"{rec.id!r} (frames 0 to {rec.frame_count})")
    placed = dataclasses.replace(demo, end=end, path=str(ctx.store.get_recording(rec.id).path))
    out = dataclasses.replace(cfg, demonstration=placed)
    if exp.check_demonstration is not None:
        exp.check_demonstration(out, rec)
    return out


def cancel(ctx: Context, run_id: str) -> RunRow:
    """Cancel a queued or running run (a finished one is returned unchanged).

    Raises:
        NotFound: no such run.
    """
    return ctx.runner.cancel(run_id)


def list_runs(ctx: Context, status: str | None = None, limit: int = 100) -> list[RunRow]:
    """Runs, newest first.

    Raises:
        InvalidParameter: an unknown status.
    """
    return ctx.store.list_runs(check_run_status(status), limit)


def get_run(ctx: Context, run_id: str) -> RunRow:
    """One run with its result.

    Raises:
        NotFound: no such run.
    """
    return ctx.store.get_run(run_id)


def events(ctx: Context, run_id: str, after: int = 0, limit: int | None = None
           ) -> list[RunEvent]:
    """A run's progress events after sequence number ``after``, in order (at most ``limit``)."""
    return ctx.store.run_events(run_id, after, limit)


def event_summary(ctx: Context, run_id: str) -> tuple[int, RunEvent | None]:
    """How many progress events a run has sent, and the last one."""
    return ctx.store.run_event_summary(run_id)


def subscribe(ctx: Context, listener: Listener) -> Callable[[], None]:
    """Hear every run update (from the dispatcher thread); returns the unsubscribe call."""
    return ctx.runner.subscribe(listener)


def experiments(ctx: Context) -> list[str]:
    """The names of the experiments runs may start."""
    return list(ctx.runner.experiments)


def config_fields(ctx: Context, experiment: str) -> list[ConfigField]:
    """An experiment's config fields (dotted paths, defaults, bounds) for inputs.

    Raises:
        NotFound: an unknown experiment.
    """
    return flat_fields(load_experiment(experiment, ctx.runner.experiments).config_type)


def config_schemas(ctx: Context) -> dict[str, dict[str, Any]]:
    """Each experiment's config as a JSON Schema (the OpenAPI page shows them)."""
    out = {}
    for name in ctx.runner.experiments:
        out[name] = config_schema(load_experiment(name, ctx.runner.experiments).config_type)
    return out


@dataclasses.dataclass(frozen=True)
class MetricSeries:
    """One learning series of a run: one seed of one method, one trial, one motion.

    Attributes:
        run_id: the run.
        name: what it is, in words (``directed, series 1``, ``trial 0``, ``waving``).
        group: the method it belongs to (series of one group are averaged together).
        x: axis name (of :data:`X_AXES`) -> (N,) values; an axis the run did not report is
            absent (``rollouts`` without a rollout count); ``wall time`` in seconds since the
            run started [s].
        metrics: metric name -> (N,) values (NaN where a report lacked it).
        phase: (N,) phase of Algorithm 1 per report (-1 unknown).
    """

    run_id: str
    name: str
    group: str
    x: dict[str, np.ndarray]
    metrics: dict[str, np.ndarray]
    phase: np.ndarray


def series(ctx: Context, run_id: str) -> list[MetricSeries]:
    """A run's learning series, from its stored progress (see :func:`run_series`).

    Raises:
        NotFound: no such run.
    """
    return run_series(ctx.store.get_run(run_id), ctx.store.run_events(run_id))


def run_series(row: RunRow, stored: Sequence[RunEvent]) -> list[MetricSeries]:
    """Split progress reports into learning series, in the order they first report.

    A report belongs to the series named by its ``method`` and its ``series`` / ``trial`` /
    ``motion`` / ``task`` index; its iteration is ``iteration`` when reported, else its rank
    in the series (1, 2, ...); ``rollouts`` is an axis when every report of the series has it.
    """
    grouped: dict[tuple[int, str, int], list[RunEvent]] = {}
    for event in stored:
        m = event.metrics
        kind = next((k for k in ("series", "trial", "motion", "task") if k in m), "")
        key = (_int(m.get("method")), kind, _int(m.get(kind)) if kind else 0)
        grouped.setdefault(key, []).append(event)
    start = row.started_at if row.started_at is not None else (
        stored[0].created_at if stored else 0.0)
    return [_one_series(row, key, evs, start) for key, evs in grouped.items()]


def _one_series(row: RunRow, key: tuple[int, str, int], evs: list[RunEvent], start: float
                ) -> MetricSeries:
    method, kind, index = key
    ms = [e.metrics for e in evs]
    x = {"iteration": np.array([float(m.get("iteration", i + 1)) for i, m in enumerate(ms)]),
         "wall time": np.array([e.created_at - start for e in evs])}
    if all(_number(m.get("rollouts")) for m in ms):
        x["rollouts"] = np.array([float(m["rollouts"]) for m in ms])
    names = sorted({k for m in ms for k, v in m.items()
                    if k not in _BOOKKEEPING and _number(v)})
    metrics = {k: np.array([float(m[k]) if _number(m.get(k)) else np.nan for m in ms])
               for k in names}
    phase = np.array([float(m["phase"]) if _number(m.get("phase")) else -1.0 for m in ms])
    group, name = _names_of(row, method, kind, index)
    return MetricSeries(row.id, name, group, x, metrics, phase)


def _names_of(row: RunRow, method: int, kind: str, index: int) -> tuple[str, str]:
    """The group (method) and the series' name in words, from the run's config."""
    methods = row.config.get("methods")
    group = (str(methods[method]) if isinstance(methods, list | tuple) and
             0 <= method < len(methods) else (f"method {method}" if method else ""))
    if kind == "motion":
        demo = row.config.get("demonstration") or {}
        motions = row.config.get("motions")
        if isinstance(demo, dict) and demo.get("recording"):
            name = f"{demo['recording']} [{demo.get('start', 0)}, {demo.get('end', '')})"
        elif isinstance(motions, list | tuple) and 0 <= index < len(motions):
            name = str(motions[index])
        else:
            name = f"motion {index}"
    elif kind == "task":
        tasks = row.config.get("tasks")
        name = (str(tasks[index]) if isinstance(tasks, list | tuple) and 0 <= index < len(tasks)
                else f"task {index}")
    else:
        name = f"{kind} {index}" if kind else "run"
    return group, f"{group}, {name}" if group else name


def _int(value: Any) -> int:
    return int(value) if _number(value) else 0


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)
