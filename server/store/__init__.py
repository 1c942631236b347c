"""SQLite index of recordings, labels, models and runs.

Arrays stay in files (the recording format of DESIGN.md); the store keeps what is needed to
list, find and join them. The database runs in WAL mode, so readers never block the writer, and
its schema is versioned: :data:`MIGRATIONS` is applied in order, each in one transaction, and
``schema_version`` records how far a file has come.

Writes go through one connection under a lock; reads use one connection per thread, so a read
never waits for a writer (WAL) nor for another reader's Python work. Every write bumps a
*generation* of what it changed (``"recordings"``, which includes labels, or ``"run:<id>"``),
so callers can cache answers built from the store and know when they are stale.
"""

from server.store.database import Store
from server.store.rows import ModelRow, RecordingRow, RunEvent, RunRow
from server.store.schema import MIGRATIONS, RUN_STATUSES, SCHEMA_VERSION

__all__ = [
    "MIGRATIONS",
    "SCHEMA_VERSION",
    "RUN_STATUSES",
    "Store",
    "RecordingRow",
    "ModelRow",
    "RunRow",
    "RunEvent",
]
