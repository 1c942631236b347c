"""Use cases of learning runs: start, cancel, list, follow; what each experiment's config is."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from core.config import ConfigField, config_schema, flat_fields
from core.errors import InvalidParameter, NotFound
from core.experiments.registry import load_experiment
from server.runs import Listener, check_run_status
from server.services.context import Context
from server.store import RunEvent, RunRow

__all__ = ["start", "cancel", "list_runs", "get_run", "events", "event_summary", "subscribe",
           "experiments", "config_fields", "config_schemas"]


def start(ctx: Context, experiment: str, config: Mapping[str, Any] | None = None) -> RunRow:
    """Validate a run's config and queue the run; it starts when a worker is free.

    Args:
        ctx: the server.
        experiment: the experiment's name.
        config: config fields, nested (``{"ilc": {"eta": 0.1}}``) or dotted (``"ilc.eta"``).

    Raises:
        InvalidParameter: an unknown experiment, or a bad config field (the message names
            its path and its bound).
        QueueFull: too many runs are waiting.
    """
    try:
        return ctx.runner.submit(experiment, dict(config or {}))
    except NotFound as exc:  # an unknown experiment is a bad request body, not a missing URL
        raise InvalidParameter(str(exc)) from exc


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


def events(ctx: Context, run_id: str, after: int = 0) -> list[RunEvent]:
    """A run's progress events after sequence number ``after``, in order."""
    return ctx.store.run_events(run_id, after)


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
