"""Learning runs: queued, executed in worker processes, streamed, cancelled, recorded.

A run executes the same experiment function the CLI runs (``core.experiments.registry``), in a
worker process of its own, never in a request thread. At most ``max_concurrent`` run at once;
up to ``max_queued`` more wait; beyond that :class:`QueueFull` is raised (HTTP 429).

Each worker reports through a pipe of its own (a worker killed mid-message can then only
spoil its own channel, never block the others): ``progress`` for each ``on_progress`` call,
then ``done`` with the result or ``failed`` with the reason. A dispatcher thread stores every
message in SQLite and hands it to the listeners (the SSE streams, the studio). A worker that
dies without a final message (killed, segfault, out of memory) marks its run failed with its
exit code. Cancelling terminates the worker. Runs still queued or running when the server
stops are marked interrupted (and, should the process be killed, at the next start).

Executors (:class:`Executor`): ``local`` starts one spawned process per run (a pool bounded by
``max_concurrent``). ``ray`` submits the same worker function as a Ray task and fans the run's
learning series out as Ray tasks too (see :mod:`server.ray_executor`); its messages come back
through a channel actor instead of a pipe. The dispatcher is the same for both.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import multiprocessing.connection as mp_connection
import os
import pickle
import threading
import time
import traceback
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

from core.config import config_to_dict
from core.errors import ApprenticeError, InvalidParameter
from core.experiments.registry import (
    EXPERIMENTS,
    ExperimentSpec,
    SeriesMap,
    load_experiment,
    make_config,
)
from server.store import RunEvent, RunRow, Store

__all__ = ["JobRunner", "QueueFull", "ExecutorError", "RunUpdate", "TERMINAL", "Executor",
           "LocalExecutor", "make_executor", "run_worker", "jsonable", "check_run_status"]

TERMINAL = ("done", "failed", "cancelled", "interrupted")

Message = tuple[str, str, Any]
"""What a worker sends: ``(kind, run_id, payload)``, kind "progress", "done" or "failed"."""


class QueueFull(ApprenticeError):
    """Too many runs are waiting already."""


class ExecutorError(ApprenticeError, RuntimeError):
    """The executor cannot run anything (for example, no Ray cluster at the address given)."""


@dataclass(frozen=True)
class RunUpdate:
    """What listeners hear: a progress event, or a change of status (with the final row)."""

    run_id: str
    kind: str  # "progress" or "status"
    event: RunEvent | None = None
    run: RunRow | None = None


Listener = Callable[[RunUpdate], None]


def jsonable(value: Any) -> Any:
    """Turn numpy scalars and arrays into plain JSON values; non-finite floats become None."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if hasattr(value, "tolist"):
        return jsonable(value.tolist())
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    return value


def run_worker(spec: ExperimentSpec, run_id: str, config: dict[str, Any], out: Any,
               map_series: SeriesMap | None = None) -> None:
    """Run one experiment in a worker process and report on ``out``.

    Args:
        spec: where the experiment lives.
        run_id: the run's id, sent back with every message.
        config: the config fields (already validated by the server).
        out: anything with ``send(message)`` receiving :data:`Message` tuples (the sending end
            of a pipe, or the Ray channel's sender).
        map_series: how an experiment with learning series maps them (None: its default,
            the builtin ``map``); ignored by experiments without series.
    """
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    os.environ.setdefault("MUJOCO_GL", "egl")
    _exit_with_parent()
    try:
        exp = load_experiment(spec.name, {spec.name: spec})
        cfg = make_config(exp.config_type, config)

        def on_progress(step: int, metrics: dict[str, float]) -> None:
            out.send(("progress", run_id, (int(step), jsonable(metrics))))

        extra = {"map_series": map_series} if map_series is not None and exp.maps_series else {}
        result = exp.run(cfg, on_progress=on_progress, **extra)
        out.send(("done", run_id, jsonable(result.to_dict())))
    except BaseException as exc:  # report everything, including SystemExit, then exit
        detail = f"{type(exc).__name__}: {exc}"
        tb = traceback.format_exc(limit=8)
        out.send(("failed", run_id, {"error": detail, "traceback": tb}))


_watching = threading.Event()


def _exit_with_parent() -> None:
    """End this worker when the process that started it is gone (even after a kill -9).

    Started once per process: a Ray worker runs many runs one after another.
    """
    if _watching.is_set():
        return
    _watching.set()
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(0.5)
            if os.getppid() != parent:
                os._exit(3)

    threading.Thread(target=watch, name="apprentice-parent-watch", daemon=True).start()


class Executor(Protocol):
    """Where runs execute. Only the dispatcher thread calls ``receive``, ``drain``, ``release``.

    A handle is whatever ``launch`` returns for one run.
    """

    def start(self) -> None:
        """Get ready to launch (connect to a cluster, ...)."""

    def launch(self, run_id: str, spec: ExperimentSpec, config: dict[str, Any]) -> Any:
        """Start :func:`run_worker` for one run; return its handle."""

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


@dataclass
class _LocalWorker:
    process: Any
    conn: Any


class LocalExecutor:
    """One spawned process per run, reporting on a pipe of its own."""

    def __init__(self) -> None:
        self._ctx = mp.get_context("spawn")

    def start(self) -> None:
        """Nothing to prepare."""

    def launch(self, run_id: str, spec: ExperimentSpec, config: dict[str, Any]) -> _LocalWorker:
        """Start a worker process."""
        receiver, sender = self._ctx.Pipe(duplex=False)
        process = self._ctx.Process(target=run_worker, args=(spec, run_id, config, sender),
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
        _terminate(handle.process)

    def release(self, handle: _LocalWorker) -> None:
        """Reap the process and close the pipe."""
        handle.process.join(timeout=1)
        handle.conn.close()

    def shutdown(self) -> None:
        """Nothing to free."""


def make_executor(name: str, ray_address: str | None = None) -> Executor:
    """The executor called ``name`` (``server.config.EXECUTORS``).

    Raises:
        InvalidParameter: an unknown name, or a Ray address for the local executor.
    """
    if name == "local":
        if ray_address is not None:
            raise InvalidParameter(f"ray_address={ray_address!r} needs executor='ray'")
        return LocalExecutor()
    if name == "ray":
        from server.ray_executor import RayExecutor

        return RayExecutor(ray_address)
    raise InvalidParameter(f"executor={name!r} is unknown; use 'local' or 'ray'")


@dataclass
class _Active:
    run_id: str
    handle: Any
    final_seen: bool = False


class JobRunner:
    """Queue, execute, cancel and record learning runs.

    Args:
        store: where runs and their events are recorded.
        max_concurrent: runs executing at once.
        max_queued: runs allowed to wait.
        experiments: the experiment table (tests may add their own).
        executor: ``"local"`` or ``"ray"`` (see :func:`make_executor`).
        ray_address: the Ray cluster (``auto`` or ``HOST:PORT``); None starts a local one.

    Raises:
        InvalidParameter: an unknown executor or a bad Ray address.
    """

    def __init__(
        self,
        store: Store,
        max_concurrent: int = 2,
        max_queued: int = 32,
        experiments: Mapping[str, ExperimentSpec] | None = None,
        executor: str = "local",
        ray_address: str | None = None,
    ) -> None:
        self.store = store
        self.max_concurrent = max_concurrent
        self.max_queued = max_queued
        self.experiments = dict(EXPERIMENTS if experiments is None else experiments)
        self.executor = make_executor(executor, ray_address)
        self._pending: list[str] = []
        self._active: dict[str, _Active] = {}
        self._listeners: list[Listener] = []
        self._closing: list[Any] = []
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # -- public API ------------------------------------------------------------------------

    def start(self) -> None:
        """Start the executor and the dispatcher thread.

        Raises:
            ExecutorError: the executor cannot start (say, no Ray cluster at the address).
        """
        self.executor.start()
        self._thread = threading.Thread(target=self._loop, name="apprentice-jobs", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the dispatcher, terminate workers, mark unfinished runs interrupted."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
        with self._lock:
            for active in self._active.values():
                self.executor.terminate(active.handle)
                self.executor.release(active.handle)
            self._active.clear()
            self._pending.clear()
        self._close_cancelled()
        self.executor.shutdown()
        self.store.mark_interrupted()

    def submit(self, experiment: str, config: Mapping[str, Any]) -> RunRow:
        """Validate and queue a run.

        Raises:
            NotFound: unknown experiment.
            InvalidParameter: a bad config field.
            QueueFull: more than ``max_queued`` runs are waiting.
        """
        exp = load_experiment(experiment, self.experiments)
        cfg = make_config(exp.config_type, dict(config))
        values = jsonable(config_to_dict(cfg))  # nested groups as nested JSON
        with self._lock:
            if len(self._pending) >= self.max_queued:
                raise QueueFull(
                    f"{len(self._pending)} runs are already waiting (max_queued_runs="
                    f"{self.max_queued}); try again when one has started"
                )
            run = self.store.add_run(uuid.uuid4().hex[:12], experiment, values)
            self._pending.append(run.id)
        return run

    def cancel(self, run_id: str) -> RunRow:
        """Cancel a queued or running run; a finished run is left as it is.

        Raises:
            NotFound: no run has this id.
        """
        run = self.store.get_run(run_id)
        with self._lock:
            if run.status in TERMINAL:
                return run
            if run_id in self._pending:
                self._pending.remove(run_id)
            active = self._active.pop(run_id, None)
            if active is not None:
                self.executor.terminate(active.handle)
                self._closing.append(active.handle)  # only the dispatcher closes pipes
            row = self.store.update_run(run_id, status="cancelled", finished_at=time.time(),
                                        error="cancelled by the user")
        self._notify(RunUpdate(run_id, "status", run=row))
        return row

    def subscribe(self, listener: Listener) -> Callable[[], None]:
        """Call ``listener`` (from the dispatcher thread) on every update; return unsubscribe."""
        with self._lock:
            self._listeners.append(listener)

        def unsubscribe() -> None:
            with self._lock:
                if listener in self._listeners:
                    self._listeners.remove(listener)

        return unsubscribe

    @property
    def running(self) -> list[str]:
        """Ids of the runs executing now."""
        with self._lock:
            return list(self._active)

    @property
    def pending(self) -> list[str]:
        """Ids of the runs waiting, in order."""
        with self._lock:
            return list(self._pending)

    # -- the dispatcher --------------------------------------------------------------------

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                self._close_cancelled()
                self._launch_pending()
                self._drain(timeout=0.1)
                self._reap()
            except Exception:  # the dispatcher must survive anything a run does
                traceback.print_exc()
                time.sleep(0.5)

    def _close_cancelled(self) -> None:
        with self._lock:
            closing, self._closing = self._closing, []
        for handle in closing:
            self.executor.release(handle)

    def _launch_pending(self) -> None:
        with self._lock:
            while self._pending and len(self._active) < self.max_concurrent:
                run_id = self._pending.pop(0)
                run = self.store.get_run(run_id)
                spec = self.experiments[run.experiment]
                handle = self.executor.launch(run_id, spec, run.config)
                self._active[run_id] = _Active(run_id, handle)
                row = self.store.update_run(run_id, status="running", started_at=time.time())
                self._notify(RunUpdate(run_id, "status", run=row))

    def _drain(self, timeout: float) -> None:
        with self._lock:
            handles = [a.handle for a in self._active.values()]
        for message in self.executor.receive(handles, timeout):
            self._handle(*message)

    def _handle(self, kind: str, run_id: str, payload: Any) -> None:
        with self._lock:
            active = self._active.get(run_id)
            if active is None:  # cancelled meanwhile: drop late messages
                return
            if kind == "progress":
                step, metrics = payload
                event = self.store.add_run_event(run_id, step, metrics)
                update = RunUpdate(run_id, "progress", event=event)
            elif kind == "done":
                active.final_seen = True
                row = self.store.update_run(run_id, status="done", finished_at=time.time(),
                                            result=payload)
                update = RunUpdate(run_id, "status", run=row)
            else:
                active.final_seen = True
                row = self.store.update_run(run_id, status="failed", finished_at=time.time(),
                                            error=payload["error"],
                                            result={"traceback": payload["traceback"]})
                update = RunUpdate(run_id, "status", run=row)
        self._notify(update)

    def _reap(self) -> None:
        with self._lock:
            dead = [a for a in self._active.values() if self.executor.ended(a.handle)]
        for active in dead:
            if not active.final_seen:  # a final message may still be on its way
                for message in self.executor.drain(active.handle):
                    self._handle(*message)
            with self._lock:
                if self._active.pop(active.run_id, None) is None:
                    continue
                reason = None if active.final_seen else self.executor.death(active.handle)
                self.executor.release(active.handle)
                if reason is not None:
                    row = self.store.update_run(
                        active.run_id, status="failed", finished_at=time.time(), error=reason)
                    update = RunUpdate(active.run_id, "status", run=row)
                else:
                    update = None
            if update is not None:
                self._notify(update)

    def _notify(self, update: RunUpdate) -> None:
        with self._lock:
            listeners = list(self._listeners)
        for listener in listeners:
            try:
                listener(update)
            except Exception:
                traceback.print_exc()


def _terminate(process: Any) -> None:
    if process.is_alive():
        process.terminate()
        process.join(timeout=5)
        if process.is_alive():
            process.kill()
            process.join(timeout=5)


def check_run_status(status: str | None) -> str | None:
    """Validate a status filter.

    Raises:
        InvalidParameter: an unknown status.
    """
    from server.store import RUN_STATUSES

    if status is not None and status not in RUN_STATUSES:
        raise InvalidParameter(f"status {status!r} is not one of {RUN_STATUSES}")
    return status



