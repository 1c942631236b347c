"""The local executor: one spawned process per run, reporting on a pipe of its own.

A worker killed mid-message can then only spoil its own channel, never block the others.
"""

from __future__ import annotations

import multiprocessing as mp
import multiprocessing.connection as mp_connection
import pickle
import time
from dataclasses import dataclass
from typing import Any

from core.experiments.registry import ExperimentSpec
from server.runs.messages import Message
from server.runs.worker import run_worker

__all__ = ["LocalExecutor"]


@dataclass
class _LocalWorker:
    process: Any
    conn: Any


class LocalExecutor:
    """One spawned process per run (the :class:`server.runs.executor.Executor` interface)."""

    def __init__(self) -> None:
        self._ctx = mp.get_context("spawn")

    def start(self) -> None:
        """Nothing to prepare."""

    def launch(self, run_id: str, spec: ExperimentSpec, config: dict[str, Any],
               memory_bytes: int | None = None) -> _LocalWorker:
        """Start a worker process (its address space limited to ``memory_bytes`` more)."""
        receiver, sender = self._ctx.Pipe(duplex=False)
        process = self._ctx.Process(target=run_worker,
                                    args=(spec, run_id, config, sender, None, memory_bytes),
                                    name=f"apprentice-run-{run_id}", daemon=True)
        process.start()
        sender.close()  # the child holds the only sending end: EOF when it dies
        return _LocalWorker(process, receiver)

    def receive(self, handles: list[_LocalWorker], timeout: float) -> list[Message]:
        """Read the pipes that have data."""
        conns = {h.conn: h for h in handles if not h.conn.closed}
        if not conns:
            time.sleep(timeout)
            return []
        ready = mp_connection.wait(list(conns), timeout=timeout)
        return [m for conn in ready for m in self.drain(conns[conn])]

    def drain(self, handle: _LocalWorker) -> list[Message]:
        """Read every message waiting on one worker's pipe."""
        messages = []
        while not handle.conn.closed:
            try:
                if not handle.conn.poll():
                    break
                messages.append(handle.conn.recv())
            except (EOFError, OSError, pickle.UnpicklingError):
                handle.conn.close()  # the worker ended (or died mid-message)
        return messages

    def ended(self, handle: _LocalWorker) -> bool:
        """Whether the process has exited."""
        return not handle.process.is_alive()

    def death(self, handle: _LocalWorker) -> str:
        """The exit code of a process that died."""
        handle.process.join(timeout=1)
        return f"the worker process died (exit code {handle.process.exitcode})"

    def terminate(self, handle: _LocalWorker) -> None:
        """SIGTERM, then SIGKILL."""
        process = handle.process
        if process.is_alive():
            process.terminate()
            process.join(timeout=5)
            if process.is_alive():
                process.kill()
                process.join(timeout=5)

    def release(self, handle: _LocalWorker) -> None:
        """Reap the process and close the pipe."""
        handle.process.join(timeout=1)
        handle.conn.close()

    def shutdown(self) -> None:
        """Nothing to free."""
