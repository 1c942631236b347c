"""The job runner: queues runs, launches them on an executor, records and broadcasts messages.

A run executes the same experiment function the CLI runs (``core.experiments.registry``), in a
worker of its own (:mod:`server.runs.worker`), never in a request thread. At most
``max_concurrent`` run at once; up to ``max_queued`` more wait; beyond that :class:`QueueFull`
is raised (HTTP 429).

A dispatcher thread launches queued runs, stores every message the workers send in SQLite and
hands it to the listeners (the SSE streams, the studio). A worker that dies without a final
message (killed, segfault, out of memory) marks its run failed with the executor's reason.
Cancelling terminates the worker. Every run has a budget (:mod:`server.runs.budget`): a config
asking for more rollouts than it allows is refused at submission; a run past its wall clock or
its number of progress events is terminated and marked failed, naming the budget, and its slot
goes to the next queued run; its worker limits its own address space. Runs still queued or
running when the server stops are marked interrupted (and, should the process be killed, at
the next start).
"""

from __future__ import annotations

import threading
import time
import traceback
import uuid
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from core.config import config_to_dict
from core.errors import ApprenticeError, InvalidParameter
from core.experiments.registry import EXPERIMENTS, ExperimentSpec, load_experiment, make_config
from core.jsonsafe import jsonable
from server.runs.budget import RunBudget, check_rollouts
from server.runs.executor import Executor
from server.runs.messages import TERMINAL, Done, Failed, Message, Progress, RunUpdate
from server.store import RUN_STATUSES, RunRow, Store

__all__ = ["JobRunner", "QueueFull", "make_executor", "check_run_status", "Listener"]

Listener = Callable[[RunUpdate], None]


class QueueFull(ApprenticeError):
    """Too many runs are waiting already."""


def make_executor(name: str, ray_address: str | None = None) -> Executor:
    """The executor called ``name`` (``server.config.EXECUTORS``).

    Raises:
        InvalidParameter: an unknown name, or a Ray address for the local executor.
    """
    if name == "local":
        if ray_address is not None:
            raise InvalidParameter(f"ray_address={ray_address!r} needs executor='ray'")
        from server.runs.local import LocalExecutor

        return LocalExecutor()
    if name == "ray":
        from server.runs.ray_backend import RayExecutor  # Ray is imported only when asked for

        return RayExecutor(ray_address)
    raise InvalidParameter(f"executor={name!r} is unknown; use 'local' or 'ray'")


def check_run_status(status: str | None) -> str | None:
    """Validate a status filter.

    Raises:
        InvalidParameter: an unknown status.
    """
    if status is not None and status not in RUN_STATUSES:
        raise InvalidParameter(f"status {status!r} is not one of {RUN_STATUSES}")
    return status


@dataclass
class _Active:
    run_id: str
    handle: Any
    started: float = 0.0  # time.monotonic() at launch
    events: int = 0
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
        budget: what each run may use (:class:`RunBudget`; its defaults when omitted).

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
        budget: RunBudget | None = None,
    ) -> None:
        self.store = store
        self.budget = budget or RunBudget()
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
        """Validate and queue a run; the stored config is the whole config, nested.

        Raises:
            NotFound: unknown experiment.
            InvalidParameter: a bad config field (the message names its path and bound), or
                more rollouts than the budget allows.
            QueueFull: more than ``max_queued`` runs are waiting.
        """
        exp = load_experiment(experiment, self.experiments)
        values = jsonable(config_to_dict(make_config(exp.config_type, dict(config))))
        check_rollouts(experiment, values, self.budget)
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

    def _end_over_budget(self, active: _Active, reason: str) -> None:
        """Terminate a run past its budget, mark it failed with ``reason``, free its slot."""
        with self._lock:
            if self._active.pop(active.run_id, None) is None:
                return
            self.executor.terminate(active.handle)
            self._closing.append(active.handle)
            row = self.store.update_run(active.run_id, status="failed", finished_at=time.time(),
                                        error=reason)
        self._notify(RunUpdate(active.run_id, "status", run=row))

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
                self._enforce_wall_clock()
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
                handle = self.executor.launch(run_id, spec, run.config,
                                              self.budget.memory_bytes)
                self._active[run_id] = _Active(run_id, handle, started=time.monotonic())
                row = self.store.update_run(run_id, status="running", started_at=time.time())
                self._notify(RunUpdate(run_id, "status", run=row))

    def _drain(self, timeout: float) -> None:
        with self._lock:
            handles = [a.handle for a in self._active.values()]
        for message in self.executor.receive(handles, timeout):
            self._handle(message)

    def _handle(self, message: Message) -> None:
        run_id = message.run_id
        over: _Active | None = None
        with self._lock:
            active = self._active.get(run_id)
            if active is None:  # cancelled meanwhile: drop late messages
                return
            if isinstance(message, Progress):
                active.events += 1
                if active.events > self.budget.max_events:
                    over = active
                else:
                    event = self.store.add_run_event(run_id, message.step, message.metrics)
                    update = RunUpdate(run_id, "progress", event=event)
            elif isinstance(message, Done):
                active.final_seen = True
                row = self.store.update_run(run_id, status="done", finished_at=time.time(),
                                            result=message.result)
                update = RunUpdate(run_id, "status", run=row)
            elif isinstance(message, Failed):
                active.final_seen = True
                row = self.store.update_run(run_id, status="failed", finished_at=time.time(),
                                            error=message.error,
                                            result={"traceback": message.traceback})
                update = RunUpdate(run_id, "status", run=row)
            else:
                raise TypeError(f"unknown message {message!r}")
        if over is not None:
            self._end_over_budget(over, f"the run sent more than {self.budget.max_events} "
                                        "progress events (run_max_events)")
            return
        self._notify(update)

    def _enforce_wall_clock(self) -> None:
        now = time.monotonic()
        with self._lock:
            late = [a for a in self._active.values() if now - a.started > self.budget.wall_s]
        for active in late:
            self._end_over_budget(active, f"the run went over its wall-clock budget of "
                                          f"{self.budget.wall_s:g} s (run_wall_s)")

    def _reap(self) -> None:
        with self._lock:
            dead = [a for a in self._active.values() if self.executor.ended(a.handle)]
        for active in dead:
            if not active.final_seen:  # a final message may still be on its way
                for message in self.executor.drain(active.handle):
                    self._handle(message)
            with self._lock:
                if self._active.pop(active.run_id, None) is None:
                    continue
                reason = None if active.final_seen else self.executor.death(active.handle)
                self.executor.release(active.handle)
                update = None
                if reason is not None:
                    row = self.store.update_run(
                        active.run_id, status="failed", finished_at=time.time(), error=reason)
                    update = RunUpdate(active.run_id, "status", run=row)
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
