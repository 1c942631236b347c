"""The function a run's worker executes: one experiment, reported message by message."""

from __future__ import annotations

import os
import traceback
from typing import Any, Protocol

from core.experiments.registry import ExperimentSpec, SeriesMap, load_experiment, make_config
from core.jsonsafe import jsonable
from server.runs.messages import Done, Failed, Message, Progress
from server.runs.watchdog import exit_with_parent

__all__ = ["Outbox", "run_worker"]


class Outbox(Protocol):
    """Where a worker sends its messages (a pipe's sending end, the Ray channel's sender)."""

    def send(self, message: Message) -> None:
        """Send one message."""


def run_worker(spec: ExperimentSpec, run_id: str, config: dict[str, Any], out: Outbox,
               map_series: SeriesMap | None = None) -> None:
    """Run one experiment in a worker process and report on ``out``.

    Args:
        spec: where the experiment lives.
        run_id: the run's id, sent back with every message.
        config: the config fields (already validated by the server).
        out: receives :class:`Progress` messages, then one :class:`Done` or :class:`Failed`.
        map_series: how an experiment with learning series maps them (None: its default,
            the builtin ``map``); ignored by experiments without series.
    """
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MUJOCO_GL", "egl")
    exit_with_parent()
    try:
        exp = load_experiment(spec.name, {spec.name: spec})
        cfg = make_config(exp.config_type, config)

        def on_progress(step: int, metrics: dict[str, float]) -> None:
            out.send(Progress(run_id, int(step), jsonable(metrics)))

        extra = {"map_series": map_series} if map_series is not None and exp.maps_series else {}
        result = exp.run(cfg, on_progress=on_progress, **extra)
        out.send(Done(run_id, jsonable(result.to_dict())))
    except BaseException as exc:  # report everything, including SystemExit, then exit
        out.send(Failed(run_id, f"{type(exc).__name__}: {exc}", traceback.format_exc(limit=8)))
