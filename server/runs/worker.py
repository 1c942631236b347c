"""The function a run's worker executes: one experiment, reported message by message.

The worker holds itself to its memory budget: before the experiment starts it sets its own
address-space limit (``RLIMIT_AS``) to what it has mapped so far plus the budget, so an
allocation past the budget fails (MemoryError) and the run ends failed with that reason.
"""

from __future__ import annotations

import os
import resource
import traceback
from pathlib import Path
from typing import Any, Protocol

from core.experiments.registry import ExperimentSpec, SeriesMap, load_experiment, make_config
from core.jsonsafe import jsonable
from server.runs.budget import over_memory_message
from server.runs.messages import Done, Failed, Message, Progress
from server.runs.watchdog import exit_with_parent

__all__ = ["Outbox", "run_worker", "limit_address_space"]


class Outbox(Protocol):
    """Where a worker sends its messages (a pipe's sending end, the Ray channel's sender)."""

    def send(self, message: Message) -> None:
        """Send one message."""


def limit_address_space(extra_bytes: int) -> int:
    """Limit this process's address space to what it maps now plus ``extra_bytes``.

    Returns:
        The limit set [bytes].
    """
    limit = _mapped_bytes() + int(extra_bytes)
    _, hard = resource.getrlimit(resource.RLIMIT_AS)
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    return limit


def _mapped_bytes() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmSize:"):
            return int(line.split()[1]) * 1024
    return 0


def run_worker(spec: ExperimentSpec, run_id: str, config: dict[str, Any], out: Outbox,
               map_series: SeriesMap | None = None, memory_bytes: int | None = None) -> None:
    """Run one experiment in a worker process and report on ``out``.

    Args:
        spec: where the experiment lives.
        run_id: the run's id, sent back with every message.
        config: the config fields (already validated by the server).
        out: receives :class:`Progress` messages, then one :class:`Done` or :class:`Failed`.
        map_series: how an experiment with learning series maps them (None: its default,
            the builtin ``map``); ignored by experiments without series.
        memory_bytes: the address space the run may add to this process (None: no limit).
    """
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MUJOCO_GL", "egl")
    exit_with_parent()
    try:
        exp = load_experiment(spec.name, {spec.name: spec})
        cfg = make_config(exp.config_type, config)
        if memory_bytes is not None:  # after the imports: the budget is the run's own growth
            limit_address_space(memory_bytes)

        def on_progress(step: int, metrics: dict[str, float]) -> None:
            out.send(Progress(run_id, int(step), jsonable(metrics)))

        extra = {"map_series": map_series} if map_series is not None and exp.maps_series else {}
        result = exp.run(cfg, on_progress=on_progress, **extra)
        out.send(Done(run_id, jsonable(result.to_dict())))
    except MemoryError:
        out.send(Failed(run_id, over_memory_message(memory_bytes or 0), traceback.format_exc(
            limit=8)))
    except BaseException as exc:  # report everything, including SystemExit, then exit
        out.send(Failed(run_id, f"{type(exc).__name__}: {exc}", traceback.format_exc(limit=8)))
