"""Use cases of learning runs: start, cancel, list, follow; what each experiment's config is."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from core.config import ConfigField, config_schema, config_to_dict, flat_fields, make_config
from core.errors import InvalidData, InvalidParameter, NotFound
from core.experiments.demonstration import Demonstration
from core.experiments.registry import LoadedExperiment, load_experiment
from server.runs import Listener, check_run_status
from server.services.context import Context
from server.store import RunEvent, RunRow

__all__ = ["start", "check_server_paths", "cancel", "list_runs", "get_run", "events",
           "event_summary", "subscribe", "experiments", "config_fields", "config_schemas"]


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
    cfg = make_config(exp.config_type, dict(config or {}))
    cfg = make_config(exp.config_type, check_server_paths(ctx, config_to_dict(cfg)))
    demo = getattr(cfg, "demonstration", None)
    if isinstance(demo, Demonstration) and demo.given:
        cfg = _with_demonstration(ctx, exp, cfg, demo)
    return ctx.runner.submit(experiment, config_to_dict(cfg))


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
