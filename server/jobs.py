"""A small job table: short background computations in the server's own process.

Learning runs go to worker processes (:mod:`server.runs`); a job here is a computation of a few
seconds that reads what the server already holds (a recording, stored models), such as finding
actions in a recording. Jobs run on ``max_running`` threads in submission order; up to
``max_queued`` more wait, beyond that :class:`~server.runs.QueueFull` (HTTP 429). Each job keeps
its progress events (``on_progress(done, total, what)``) and, when it ends, its result or its
error. The table keeps the newest ``keep`` finished jobs; older ones are forgotten. Jobs live in
memory: a restart forgets them (they are quick to ask for again). A job is cancelled at its next
progress call.
"""

from __future__ import annotations

import itertools
import threading
import time
import traceback
import uuid
from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

from core.errors import ApprenticeError, NotFound
from server.runs import QueueFull

__all__ = ["JOB_STATUSES", "Job", "JobProgress", "JobTable", "Work"]

JOB_STATUSES = ("queued", "running", "done", "failed", "cancelled")
_FINAL = ("done", "failed", "cancelled")

Work = Callable[[Callable[[int, int, str], None]], dict[str, Any]]
"""A job's computation: called with its progress callback, returns a JSON-safe result."""


class _Cancelled(Exception):
    """Raised inside a cancelled job at its next progress call."""


@dataclass(frozen=True)
class JobProgress:
    """One progress event: ``done`` of ``total`` steps, the last one ``what``."""

    seq: int
    done: int
    total: int
    what: str


@dataclass(frozen=True)
class Job:
    """A snapshot of one job.

    Attributes:
        id: its id.
        kind: what it computes (``"extraction"``).
        status: one of :data:`JOB_STATUSES`.
        request: what was asked for (JSON-safe).
        created_at: when it was submitted [s since the epoch].
        started_at: when it began to run.
        finished_at: when it ended.
        progress: its progress events, in order.
        result: its result when done.
        error: why it failed or was cancelled.
    """

    id: str
    kind: str
    status: str
    request: dict[str, Any]
    created_at: float
    started_at: float | None = None
    finished_at: float | None = None
    progress: tuple[JobProgress, ...] = ()
    result: dict[str, Any] | None = None
    error: str | None = None

    @property
    def final(self) -> bool:
        """Whether the job has ended (done, failed or cancelled)."""
        return self.status in _FINAL


@dataclass
class _Entry:
    job: Job
    work: Work
    cancel: bool = False
    seq: itertools.count = field(default_factory=lambda: itertools.count(1))


class JobTable:
    """Run jobs on a few threads; keep their progress and results (module docstring).

    Args:
        max_running: jobs computing at once.
        max_queued: jobs allowed to wait.
        keep: finished jobs remembered.
    """

    def __init__(self, max_running: int = 1, max_queued: int = 16, keep: int = 200) -> None:
        self.max_running, self.max_queued, self.keep = max_running, max_queued, keep
        self._entries: OrderedDict[str, _Entry] = OrderedDict()
        self._waiting: deque[str] = deque()
        self._changed = threading.Condition()
        self._threads: list[threading.Thread] = []
        self._closed = False

    def submit(self, kind: str, request: dict[str, Any], work: Work) -> Job:
        """Queue a job.

        Raises:
            QueueFull: ``max_queued`` jobs are waiting already.
        """
        with self._changed:
            if self._closed:
                raise QueueFull("the server is shutting down; no new jobs")
            if len(self._waiting) >= self.max_queued:
                raise QueueFull(f"{len(self._waiting)} jobs are already waiting (at most "
                                f"{self.max_queued}); try again when one has finished")
            job = Job(uuid.uuid4().hex[:12], kind, "queued", request, time.time())
            self._entries[job.id] = _Entry(job, work)
            self._waiting.append(job.id)
            self._start_threads()
            self._changed.notify_all()
            return job

    def get(self, job_id: str) -> Job:
        """The job's current snapshot.

        Raises:
            NotFound: no such job (or forgotten).
        """
        with self._changed:
            entry = self._entries.get(job_id)
            if entry is None:
                raise NotFound(f"job {job_id!r} does not exist (jobs are kept in memory, the "
                               f"newest {self.keep} finished ones)")
            return entry.job

    def list(self, kind: str | None = None) -> list[Job]:
        """The jobs, newest first."""
        with self._changed:
            jobs = [e.job for e in self._entries.values()]
        return [j for j in reversed(jobs) if kind is None or j.kind == kind]

    def wait(self, job_id: str, timeout_s: float, after: int = -1) -> Job:
        """The job once it has ended, has a progress event past ``after``, or timeout_s passed.

        Raises:
            NotFound: no such job.
        """
        deadline = time.monotonic() + timeout_s
        with self._changed:
            while True:
                job = self.get(job_id)
                newer = after >= 0 and job.progress and job.progress[-1].seq > after
                left = deadline - time.monotonic()
                if job.final or newer or left <= 0:
                    return job
                self._changed.wait(left)

    def cancel(self, job_id: str) -> Job:
        """Cancel a waiting job now, a running one at its next progress call.

        Raises:
            NotFound: no such job.
        """
        with self._changed:
            entry = self._entries.get(job_id)
            if entry is None:
                return self.get(job_id)
            if entry.job.status == "queued":
                self._waiting.remove(job_id)
                self._finish(entry, "cancelled", error="cancelled by the user")
            elif entry.job.status == "running":
                entry.cancel = True
            return entry.job

    def close(self) -> None:
        """Cancel every job and stop the threads (waits for the running ones to notice)."""
        with self._changed:
            self._closed = True
            for job_id in list(self._waiting):
                self._finish(self._entries[job_id], "cancelled", error="the server stopped")
            self._waiting.clear()
            for entry in self._entries.values():
                entry.cancel = True
            self._changed.notify_all()
        for thread in self._threads:
            thread.join(timeout=10)

    # -- the threads -----------------------------------------------------------------------

    def _start_threads(self) -> None:
        self._threads = [t for t in self._threads if t.is_alive()]
        while len(self._threads) < self.max_running:
            thread = threading.Thread(target=self._loop, name="apprentice-job", daemon=True)
            self._threads.append(thread)
            thread.start()

    def _loop(self) -> None:
        while True:
            with self._changed:
                while not self._waiting and not self._closed:
                    self._changed.wait()
                if self._closed:
                    return
                entry = self._entries[self._waiting.popleft()]
                entry.job = replace(entry.job, status="running", started_at=time.time())
                self._changed.notify_all()
            self._run(entry)

    def _run(self, entry: _Entry) -> None:
        def progress(done: int, total: int, what: str) -> None:
            with self._changed:
                if entry.cancel:
                    raise _Cancelled
                event = JobProgress(next(entry.seq), int(done), int(total), str(what))
                entry.job = replace(entry.job, progress=(*entry.job.progress, event))
                self._changed.notify_all()

        try:
            result = entry.work(progress)
        except _Cancelled:
            outcome: tuple[str, dict[str, Any] | None, str | None] = (
                "cancelled", None, "cancelled by the user")
        except ApprenticeError as exc:
            outcome = ("failed", None, str(exc))
        except Exception as exc:  # a bug: keep the server alive, say what happened
            traceback.print_exc()
            outcome = ("failed", None, f"{type(exc).__name__}: {exc}")
        else:
            outcome = ("done", result, None)
        with self._changed:
            self._finish(entry, outcome[0], outcome[1], outcome[2])

    def _finish(self, entry: _Entry, status: str, result: dict[str, Any] | None = None,
                error: str | None = None) -> None:
        entry.job = replace(entry.job, status=status, finished_at=time.time(), result=result,
                            error=error)
        finished = [k for k, e in self._entries.items() if e.job.final]
        for old in finished[: max(0, len(finished) - self.keep)]:
            del self._entries[old]
        self._changed.notify_all()
