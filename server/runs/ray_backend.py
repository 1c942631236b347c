"""The Ray backend of the job runner: runs, and the learning series inside them, as Ray tasks.

A run is one Ray task executing :func:`server.runs.worker.run_worker`, the function the local
executor runs in a process. Its learning series (the via-point experiment's
``len(methods) * series``, the liquid experiment's trials) fan out as Ray tasks of their own
through :func:`ray_map`, a :data:`~core.experiments.registry.SeriesMap`; each series seeds
itself from the run's config, so the results equal the local ones.

Progress. A run task cannot write to the server's pipes, possibly on another machine: it sends
its messages, in batches, to a channel actor that the server empties every dispatcher cycle
(one caller's actor calls execute in submission order, so a run's messages stay in order).
The final message is sent and awaited before the task returns. With fanned-out series the
experiment reports a series' iterations when it has finished, in series order.

Faults and cancelling. A run task is never retried (``max_retries=0``): a worker that dies
marks its run failed with Ray's reason. Each run task gets a worker process of its own
(``max_calls=1``), so the address-space limit it sets (:func:`~server.runs.worker.run_worker`)
ends with it; its series tasks run in other workers, under Ray's own memory monitor.
Cancelling force-kills the run task and, recursively, its series tasks. A series task whose
worker dies is retried by Ray (it is deterministic).

Cluster. ``address=None`` starts a local Ray instance owned by the server (stopped with it);
``"auto"`` or ``"HOST:PORT"`` connects to a running cluster. A process already connected to
Ray (a test's ``ray.init``) is used as it is.
"""

from __future__ import annotations

import os
import re
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import ray
import ray.exceptions

from core.errors import InvalidParameter
from core.experiments.registry import ExperimentSpec
from server.runs.executor import ExecutorError
from server.runs.messages import Message, is_final
from server.runs.worker import run_worker

__all__ = ["RayExecutor", "ray_map", "connect", "check_address"]

_ADDRESS = re.compile(r"^(?:ray://)?[A-Za-z0-9.\-]+:\d{1,5}$")
FLUSH_PERIOD_S = 0.05  # how often a run task sends its buffered progress [s]


def check_address(address: str | None) -> str | None:
    """Validate a Ray address: None (start a local cluster), ``auto`` or ``HOST:PORT``.

    Raises:
        InvalidParameter: anything else.
    """
    if address is None or address == "auto" or _ADDRESS.match(address):
        return address
    raise InvalidParameter(
        f"ray_address={address!r} is not 'auto' or HOST:PORT (for example 10.0.0.5:6379)")


def connect(address: str | None = None) -> bool:
    """Connect this process to Ray.

    Args:
        address: None starts a new local instance; ``auto`` or ``HOST:PORT`` joins a cluster.

    Returns:
        True when this call started a local instance (the caller then shuts it down).

    Raises:
        ExecutorError: no cluster answers at ``address``.
    """
    if ray.is_initialized():
        return False
    try:
        ray.init(address=address or "local", include_dashboard=False, log_to_driver=False)
    except ConnectionError as exc:
        raise ExecutorError(f"no Ray cluster at {address!r}: {exc}") from exc
    return address is None


@ray.remote
def _apply(fn: Callable[[Any], Any], item: Any) -> Any:
    os.environ.setdefault("MUJOCO_GL", "egl")
    return fn(item)


def ray_map(fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
    """``map`` over Ray: every item becomes a Ray task at once; results come in item order.

    Args:
        fn: a picklable function of one item (a module-level function or a ``partial`` of one).
        items: picklable items.

    Yields:
        ``fn(item)`` for each item, in order, each as soon as it and those before it are done.
        Closing the generator early cancels the tasks not yet read.
    """
    fn_ref = ray.put(fn)
    refs = [_apply.remote(fn_ref, item) for item in items]
    read = 0
    try:
        for ref in refs:
            value = ray.get(ref)
            read += 1  # before the yield: a consumer that stops after the last item cancels none
            yield value
    finally:
        _cancel_unfinished(refs[read:])


def _cancel_unfinished(refs: list[Any], **options: bool) -> None:
    """Cancel the tasks of ``refs`` that have not finished.

    Cancelling a task that has just finished can race with Ray's own bookkeeping of its
    completion and abort the owning process (Ray 2.61: "Tried to complete task that was not
    pending"), so finished tasks are left alone.
    """
    if not refs:
        return
    _, unfinished = ray.wait(refs, num_returns=len(refs), timeout=0)
    for ref in unfinished:
        ray.cancel(ref, **options)


@ray.remote(num_cpus=0)
class _Channel:
    """The server's mailbox: run tasks put batches of messages, the dispatcher takes them all."""

    def __init__(self) -> None:
        self._messages: list[Message] = []

    def put(self, messages: list[Message]) -> None:
        self._messages.extend(messages)

    def take(self) -> list[Message]:
        out, self._messages = self._messages, []
        return out


class _Sender:
    """``out`` of :func:`run_worker` in a Ray task: progress batched, final messages awaited.

    Its flushing thread ends with the final message (Ray reuses worker processes).
    """

    def __init__(self, channel: Any) -> None:
        self._channel = channel
        self._buffer: list[Message] = []
        self._lock = threading.Lock()
        self._closed = threading.Event()
        threading.Thread(target=self._flush_loop, name="apprentice-ray-sender",
                         daemon=True).start()

    def send(self, message: Message) -> None:
        with self._lock:
            self._buffer.append(message)
        if is_final(message):
            self._closed.set()
            ref = self._flush()
            if ref is not None:
                ray.get(ref)  # the actor ran every batch before this one too

    def _flush(self) -> Any:
        with self._lock:  # taking and submitting under one lock keeps the batches in order
            if not self._buffer:
                return None
            batch, self._buffer = self._buffer, []
            return self._channel.put.remote(batch)

    def _flush_loop(self) -> None:
        while not self._closed.wait(FLUSH_PERIOD_S):
            self._flush()


@ray.remote(max_retries=0, max_calls=1)  # a fresh worker a run: its RLIMIT_AS ends with it
def _run_task(spec: ExperimentSpec, run_id: str, config: dict[str, Any], channel: Any,
              memory_bytes: int | None = None) -> None:
    run_worker(spec, run_id, config, _Sender(channel), map_series=ray_map,
               memory_bytes=memory_bytes)


@dataclass(frozen=True)
class _RayRun:
    run_id: str
    ref: Any  # ray.ObjectRef of the run task


class RayExecutor:
    """Runs as Ray tasks (the :class:`server.runs.executor.Executor` interface).

    Args:
        address: the cluster (``auto`` or ``HOST:PORT``); None starts a local instance.

    Raises:
        InvalidParameter: a malformed address.
    """

    def __init__(self, address: str | None = None) -> None:
        self.address = check_address(address)
        self._owns_cluster = False
        self._channel: Any = None

    def start(self) -> None:
        """Connect to Ray and create the channel actor.

        Raises:
            ExecutorError: no cluster at the address.
        """
        self._owns_cluster = connect(self.address)
        self._channel = _Channel.remote()  # type: ignore[attr-defined]  # added by @ray.remote

    def launch(self, run_id: str, spec: ExperimentSpec, config: dict[str, Any],
               memory_bytes: int | None = None) -> _RayRun:
        """Submit the run task (in a worker of its own, limited to ``memory_bytes`` more)."""
        return _RayRun(run_id, _run_task.remote(spec, run_id, config, self._channel,
                                                memory_bytes))

    def receive(self, handles: list[_RayRun], timeout: float) -> list[Message]:
        """Everything in the channel; waits ``timeout`` when it is empty."""
        messages = self._take() if handles else []
        if not messages:
            time.sleep(timeout)
        return messages

    def drain(self, handle: _RayRun) -> list[Message]:
        """Everything in the channel (an ended run's final messages are there already)."""
        return self._take()

    def ended(self, handle: _RayRun) -> bool:
        """Whether the run task has finished, failed or been cancelled."""
        ready, _ = ray.wait([handle.ref], timeout=0)
        return bool(ready)

    def death(self, handle: _RayRun) -> str:
        """Ray's reason for a run task that ended without a final message."""
        try:
            ray.get(handle.ref, timeout=5)
        except ray.exceptions.RayError as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
            return f"the Ray worker died ({type(exc).__name__}: {first})"
        return "the Ray task ended without reporting a result"

    def terminate(self, handle: _RayRun) -> None:
        """Kill the run task and its series tasks (unless it has just finished)."""
        _cancel_unfinished([handle.ref], force=True, recursive=True)

    def release(self, handle: _RayRun) -> None:
        """Nothing is held per run."""

    def shutdown(self) -> None:
        """Remove the channel; stop the local instance if this executor started it."""
        if self._channel is not None:
            ray.kill(self._channel)
            self._channel = None
        if self._owns_cluster:
            ray.shutdown()
            self._owns_cluster = False

    def _take(self) -> list[Message]:
        return ray.get(self._channel.take.remote())
