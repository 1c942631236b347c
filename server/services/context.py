"""What every use case works on: the server's settings, store, recordings and job runner."""

from __future__ import annotations

from dataclasses import dataclass, field

from server.config import Settings
from server.databuild import DataBuilder
from server.jobs import JobTable
from server.library import Library
from server.runs import JobRunner
from server.store import Store

__all__ = ["Context"]


@dataclass(frozen=True)
class Context:
    """The server's parts, built once by the app's lifespan and shared by REST and the studio.

    Attributes:
        settings: limits, folders, budgets.
        store: the SQLite index.
        library: the recordings on disk (and their cache).
        runner: the job runner of learning runs.
        builder: the first-start build of the embedded data (None: none was needed or asked).
        jobs: short background jobs in this process (finding actions in a recording).
    """

    settings: Settings
    store: Store
    library: Library
    runner: JobRunner
    builder: DataBuilder | None = None
    jobs: JobTable = field(default_factory=JobTable)
