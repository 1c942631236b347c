"""What a run's worker sends to the server, and what the runner tells its listeners.

A worker sends :class:`Progress` for each ``on_progress`` call, then exactly one final message,
:class:`Done` with the result or :class:`Failed` with the reason. The messages are frozen
dataclasses of plain values (they cross process and machine boundaries by pickle, from our own
workers only, never from users).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from server.store import RunEvent, RunRow

__all__ = ["Progress", "Done", "Failed", "Message", "RunUpdate", "TERMINAL", "is_final"]

TERMINAL = ("done", "failed", "cancelled", "interrupted")
"""Run statuses that do not change any more."""


@dataclass(frozen=True)
class Progress:
    """One ``on_progress(step, metrics)`` call of a run."""

    run_id: str
    step: int
    metrics: dict[str, Any]


@dataclass(frozen=True)
class Done:
    """A run finished; ``result`` is its result's JSON-safe ``to_dict()``."""

    run_id: str
    result: dict[str, Any]


@dataclass(frozen=True)
class Failed:
    """A run raised; ``error`` is ``"Type: message"``, ``traceback`` its last frames."""

    run_id: str
    error: str
    traceback: str


Message = Progress | Done | Failed


def is_final(message: Message) -> bool:
    """Whether ``message`` ends its run."""
    return not isinstance(message, Progress)


@dataclass(frozen=True)
class RunUpdate:
    """What listeners hear: a progress event, or a change of status (with the final row)."""

    run_id: str
    kind: str  # "progress" or "status"
    event: RunEvent | None = None
    run: RunRow | None = None
