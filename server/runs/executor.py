"""Where runs execute: the interface every executor offers the runner's dispatcher."""

from __future__ import annotations

from typing import Any, Protocol

from core.errors import ApprenticeError
from core.experiments.registry import ExperimentSpec
from server.runs.messages import Message

__all__ = ["Executor", "ExecutorError"]


class ExecutorError(ApprenticeError, RuntimeError):
    """The executor cannot run anything (for example, no Ray cluster at the address given)."""


class Executor(Protocol):
    """Where runs execute. Only the dispatcher thread calls ``receive``, ``drain``, ``release``.

    A handle is whatever ``launch`` returns for one run.
    """

    def start(self) -> None:
        """Get ready to launch (connect to a cluster, ...)."""

    def launch(self, run_id: str, spec: ExperimentSpec, config: dict[str, Any],
               memory_bytes: int | None = None) -> Any:
        """Start :func:`server.runs.worker.run_worker` for one run; return its handle.

        ``memory_bytes`` is the address space the run's worker may add (``RLIMIT_AS``).
        """

    def receive(self, handles: list[Any], timeout: float) -> list[Message]:
        """Messages that arrived (waiting at most ``timeout`` seconds), in order per run."""

    def drain(self, handle: Any) -> list[Message]:
        """Everything still waiting for an ended run (and possibly for others)."""

    def ended(self, handle: Any) -> bool:
        """Whether the run's worker has ended (normally or not)."""

    def death(self, handle: Any) -> str:
        """Why an ended worker sent no final message."""

    def terminate(self, handle: Any) -> None:
        """End the run's worker now."""

    def release(self, handle: Any) -> None:
        """Free what the handle holds (pipes)."""

    def shutdown(self) -> None:
        """Free the executor's own resources."""
