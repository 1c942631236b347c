"""The SQLite store: one locked write connection, one read connection a thread."""

from __future__ import annotations

import json
import sqlite3
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from core.errors import NotFound, StoreError
from core.io.labels import Segment
from server.store.rows import (
    ModelRow,
    RecordingRow,
    RunEvent,
    RunRow,
    model_row,
    recording_row,
    run_row,
)
from server.store.schema import MIGRATIONS, RUN_STATUSES, SCHEMA_VERSION, read_version

_MAX_SEQ = 2**62  # sequence numbers past this cannot exist (SQLite integers are 64-bit)


class Store:
    """The SQLite store. Thread-safe: a locked write connection, one read connection a thread.

    Args:
        path: the database file; its folder is created if missing.

    Raises:
        StoreError: the folder cannot be created or written, or the file is not a database.
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._lock = threading.RLock()
        self._local = threading.local()
        self._readers: dict[threading.Thread, sqlite3.Connection] = {}
        self._generations: dict[str, int] = {}
        self._closed = False
        self._version = 0
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
            self._db.row_factory = sqlite3.Row
            self._db.execute("PRAGMA journal_mode=WAL")
            self._db.execute("PRAGMA foreign_keys=ON")
            self._db.execute("PRAGMA synchronous=NORMAL")
            self._db.execute("PRAGMA busy_timeout=5000")
            self.migrate()
        except (sqlite3.Error, OSError) as exc:
            raise StoreError(f"cannot open the store at {self.path}: {exc}") from exc

    # -- lifecycle ---------------------------------------------------------------------------

    def close(self) -> None:
        """Close the connections (checkpointing the WAL)."""
        with self._lock:
            self._closed = True
            for reader in self._readers.values():
                reader.close()
            self._readers.clear()
            self._db.close()

    def __enter__(self) -> Store:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def version(self) -> int:
        """The schema version of the open file, as :meth:`migrate` left it.

        No lock is taken, so the health check never waits behind a write.
        """
        return self._version

    def migrate(self, target: int = SCHEMA_VERSION) -> int:
        """Apply the migrations from the file's version up to ``target``; return the version."""
        with self._lock:
            self._db.execute("CREATE TABLE IF NOT EXISTS schema_version (version INTEGER)")
            current = read_version(self._db)
            if current > SCHEMA_VERSION:
                raise StoreError(
                    f"{self.path} has schema version {current}; this Apprentice knows up to "
                    f"{SCHEMA_VERSION}: upgrade Apprentice"
                )
            for version in range(current + 1, target + 1):
                self._apply(version)
            self._version = read_version(self._db)
            return self._version

    def _apply(self, version: int) -> None:
        statements = [s for s in MIGRATIONS[version - 1].split(";") if s.strip()]
        with self._transaction() as db:
            for statement in statements:
                db.execute(statement)
            db.execute("DELETE FROM schema_version")
            db.execute("INSERT INTO schema_version (version) VALUES (?)", (version,))

    @contextmanager
    def _transaction(self) -> Iterator[sqlite3.Connection]:
        with self._lock:
            try:
                self._db.execute("BEGIN IMMEDIATE")
                yield self._db
                self._db.execute("COMMIT")
            except sqlite3.Error as exc:
                self._db.execute("ROLLBACK")
                raise StoreError(f"store write failed: {exc}") from exc
            except BaseException:
                self._db.execute("ROLLBACK")
                raise

    def _query(self, sql: str, args: Sequence[Any] = ()) -> list[sqlite3.Row]:
        try:
            return self._reader().execute(sql, args).fetchall()
        except sqlite3.Error as exc:
            raise StoreError(f"store read failed: {exc}") from exc

    def _reader(self) -> sqlite3.Connection:
        """This thread's read connection (autocommit: each SELECT sees the last commit)."""
        db = getattr(self._local, "db", None)
        if db is None:
            with self._lock:
                if self._closed:
                    raise sqlite3.ProgrammingError("the store is closed")
                db = sqlite3.connect(self.path, check_same_thread=False, isolation_level=None)
                db.row_factory = sqlite3.Row
                db.execute("PRAGMA busy_timeout=5000")
                db.execute("PRAGMA query_only=ON")
                for thread in [t for t in self._readers if not t.is_alive()]:
                    self._readers.pop(thread).close()  # thread pools retire idle threads
                self._readers[threading.current_thread()] = db
            self._local.db = db
        return db

    # -- generations ---------------------------------------------------------------------------

    def generation(self, topic: str) -> int:
        """How many writes changed ``topic`` so far (``"recordings"``, ``"models"``, ``"run:ID"``).

        Read it *before* reading the data a cached answer is built from: a write bumps it after
        its commit, so an answer stored under the generation read is never newer than it claims.
        """
        return self._generations.get(topic, 0) + self._generations.get("*", 0)

    def _bump(self, topic: str) -> None:
        """Count one committed write of ``topic`` (``"*"``: everything)."""
        with self._lock:
            self._generations[topic] = self._generations.get(topic, 0) + 1

    def _one(self, table: str, kind: str, key: str) -> sqlite3.Row:
        """The row of ``table`` with id ``key``; NotFound naming the ``kind`` otherwise."""
        rows = self._query(f"SELECT * FROM {table} WHERE id = ?", (key,))
        if not rows:
            raise NotFound(f"{kind} {key!r} does not exist")
        return rows[0]

    @staticmethod
    def _written(db: sqlite3.Connection, table: str, key: str) -> sqlite3.Row:
        """The row a write is about to commit, read inside its transaction.

        A write returns this row instead of reading it after its commit: a read that failed
        after the commit would raise :class:`StoreError` (HTTP 503) for a write that happened.
        """
        return db.execute(f"SELECT * FROM {table} WHERE id = ?", (key,)).fetchone()

    # -- recordings ----------------------------------------------------------------------------

    def add_recording(self, row: RecordingRow,
                      labels: Sequence[Segment] | None = None) -> RecordingRow:
        """Insert (or replace) a recording's index row and return it with its creation time.

        Args:
            row: the index row.
            labels: if given, the recording's labels (validated by the caller), replaced in
                the same transaction: a recording is never indexed without them.
        """
        created = row.created_at or time.time()
        with self._transaction() as db:
            db.execute(
                "INSERT OR REPLACE INTO recordings VALUES (?,?,?,?,?,?,?,?)",
                (row.id, row.task, row.source, row.fps, row.frames, row.path, created,
                 json.dumps(row.meta)),
            )
            if labels is not None:
                _replace_labels(db, row.id, labels)
            out = recording_row(self._written(db, "recordings", row.id))
        self._bump("recordings")
        return out

    def get_recording(self, recording_id: str) -> RecordingRow:
        """Return one recording.

        Raises:
            NotFound: no recording has this id.
        """
        return recording_row(self._one("recordings", "recording", recording_id))

    def list_recordings(
        self, task: str | None = None, source: str | None = None, limit: int = 100, offset: int = 0
    ) -> tuple[list[RecordingRow], int]:
        """Return a page of recordings (ordered by id) and the total count of the filter."""
        where, args = _where({"task": task, "source": source})
        total = self._query(f"SELECT COUNT(*) FROM recordings{where}", args)[0][0]
        rows = self._query(
            f"SELECT * FROM recordings{where} ORDER BY id LIMIT ? OFFSET ?", [*args, limit, offset]
        )
        return [recording_row(r) for r in rows], int(total)

    def delete_recording(self, recording_id: str) -> None:
        """Delete a recording and its labels.

        Raises:
            NotFound: no recording has this id.
        """
        with self._transaction() as db:
            cur = db.execute("DELETE FROM recordings WHERE id = ?", (recording_id,))
        self._bump("recordings")
        if cur.rowcount == 0:
            raise NotFound(f"recording {recording_id!r} does not exist")

    def tasks(self) -> list[str]:
        """The task names of all recordings, sorted."""
        return [r[0] for r in self._query("SELECT DISTINCT task FROM recordings ORDER BY task")]

    def actions(self) -> list[str]:
        """The action names used in any label, sorted."""
        return [r[0] for r in self._query("SELECT DISTINCT action FROM labels ORDER BY action")]

    def labelled_ids(self) -> set[str]:
        """Ids of the recordings that have at least one label."""
        return {r[0] for r in self._query("SELECT DISTINCT recording_id FROM labels")}

    # -- labels --------------------------------------------------------------------------------

    def set_labels(self, recording_id: str, segments: Sequence[Segment]) -> list[Segment]:
        """Replace the labels of a recording (validated by the caller) and return them."""
        self.get_recording(recording_id)
        with self._transaction() as db:
            _replace_labels(db, recording_id, segments)
            rows = db.execute(
                'SELECT action, start, "end" FROM labels WHERE recording_id = ? '
                "ORDER BY start, action", (recording_id,)).fetchall()
        self._bump("recordings")
        return [Segment(r[0], int(r[1]), int(r[2])) for r in rows]

    def get_labels(self, recording_id: str) -> list[Segment]:
        """Return the labels of a recording, ordered by start frame."""
        self.get_recording(recording_id)
        rows = self._query(
            'SELECT action, start, "end" FROM labels WHERE recording_id = ? ORDER BY start, action',
            (recording_id,),
        )
        return [Segment(r[0], int(r[1]), int(r[2])) for r in rows]

    # -- models --------------------------------------------------------------------------------

    def add_model(self, row: ModelRow) -> ModelRow:
        """Insert a trained model and return it."""
        with self._transaction() as db:
            db.execute(
                "INSERT INTO models VALUES (?,?,?,?,?,?,?)",
                (row.id, row.kind, row.action, json.dumps(row.recordings), json.dumps(row.params),
                 json.dumps(row.body), row.created_at or time.time()),
            )
            out = model_row(self._written(db, "models", row.id))
        self._bump("models")
        return out

    def get_model(self, model_id: str) -> ModelRow:
        """Return one model.

        Raises:
            NotFound: no model has this id.
        """
        return model_row(self._one("models", "model", model_id))

    def list_models(self, kind: str | None = None, action: str | None = None) -> list[ModelRow]:
        """Return the models, newest first."""
        where, args = _where({"kind": kind, "action": action})
        rows = self._query(f"SELECT * FROM models{where} ORDER BY created_at DESC", args)
        return [model_row(r) for r in rows]

    # -- runs ----------------------------------------------------------------------------------

    def add_run(self, run_id: str, experiment: str, config: dict[str, Any]) -> RunRow:
        """Insert a queued run."""
        with self._transaction() as db:
            db.execute(
                "INSERT INTO runs (id, experiment, status, config, created_at) VALUES (?,?,?,?,?)",
                (run_id, experiment, "queued", json.dumps(config), time.time()),
            )
            out = run_row(self._written(db, "runs", run_id))
        self._bump(f"run:{run_id}")
        return out

    def update_run(self, run_id: str, **fields: Any) -> RunRow:
        """Set some of: status, started_at, finished_at, error, result.

        Raises:
            StoreError: an unknown field or status.
            NotFound: no run has this id.
        """
        allowed = {"status", "started_at", "finished_at", "error", "result"}
        if set(fields) - allowed:
            raise StoreError(f"unknown run fields {sorted(set(fields) - allowed)}")
        if "status" in fields and fields["status"] not in RUN_STATUSES:
            raise StoreError(f"run status {fields['status']!r} is not one of {RUN_STATUSES}")
        if "result" in fields and fields["result"] is not None:
            fields["result"] = json.dumps(fields["result"])
        sets = ", ".join(f"{k} = ?" for k in fields)
        with self._transaction() as db:
            cur = db.execute(f"UPDATE runs SET {sets} WHERE id = ?", [*fields.values(), run_id])
            row = self._written(db, "runs", run_id) if cur.rowcount else None
        self._bump(f"run:{run_id}")
        if row is None:
            raise NotFound(f"run {run_id!r} does not exist")
        return run_row(row)

    def get_run(self, run_id: str) -> RunRow:
        """Return one run.

        Raises:
            NotFound: no run has this id.
        """
        return run_row(self._one("runs", "run", run_id))

    def list_runs(self, status: str | None = None, limit: int = 100) -> list[RunRow]:
        """Return runs, newest first."""
        where, args = _where({"status": status})
        rows = self._query(f"SELECT * FROM runs{where} ORDER BY created_at DESC LIMIT ?",
                           [*args, limit])
        return [run_row(r) for r in rows]

    def mark_interrupted(self) -> list[str]:
        """Mark runs left queued or running by a previous process as interrupted."""
        with self._transaction() as db:
            ids = [r[0] for r in db.execute(
                "SELECT id FROM runs WHERE status IN ('queued', 'running')").fetchall()]
            db.execute(
                "UPDATE runs SET status = 'interrupted', finished_at = ?, "
                "error = 'the server stopped before the run finished' "
                "WHERE status IN ('queued', 'running')",
                (time.time(),),
            )
        self._bump("*")
        return ids

    def add_run_event(self, run_id: str, step: int, metrics: dict[str, Any]) -> RunEvent:
        """Append one progress event to a run and return it with its sequence number."""
        with self._transaction() as db:
            seq = db.execute(
                "SELECT COALESCE(MAX(seq), 0) + 1 FROM run_events WHERE run_id = ?", (run_id,)
            ).fetchone()[0]
            now = time.time()
            db.execute(
                "INSERT INTO run_events VALUES (?,?,?,?,?)",
                (run_id, seq, step, json.dumps(metrics), now),
            )
        self._bump(f"run:{run_id}")
        return RunEvent(run_id, int(seq), step, metrics, now)

    def run_event_summary(self, run_id: str) -> tuple[int, RunEvent | None]:
        """The number of a run's progress events and the last one (cheap: two indexed reads)."""
        rows = self._query(
            "SELECT seq, step, metrics FROM run_events WHERE run_id = ? ORDER BY seq DESC "
            "LIMIT 1", (run_id,))
        if not rows:
            return 0, None
        r = rows[0]
        return int(r[0]), RunEvent(run_id, int(r[0]), int(r[1]), json.loads(r[2]))

    def run_events(self, run_id: str, after: int = 0, limit: int | None = None
                   ) -> list[RunEvent]:
        """Return a run's progress events with ``seq > after``, in order (at most ``limit``)."""
        rows = self._query(
            "SELECT seq, step, metrics, created_at FROM run_events WHERE run_id = ? AND seq > ? "
            "ORDER BY seq LIMIT ?",
            (run_id, min(after, _MAX_SEQ), -1 if limit is None else limit),
        )
        return [RunEvent(run_id, int(r[0]), int(r[1]), json.loads(r[2]), float(r[3]))
                for r in rows]



def _where(filters: dict[str, Any]) -> tuple[str, list[Any]]:
    used = {k: v for k, v in filters.items() if v is not None}
    if not used:
        return "", []
    return " WHERE " + " AND ".join(f"{k} = ?" for k in used), list(used.values())


def _replace_labels(db: sqlite3.Connection, recording_id: str,
                    segments: Sequence[Segment]) -> None:
    db.execute("DELETE FROM labels WHERE recording_id = ?", (recording_id,))
    db.executemany("INSERT INTO labels VALUES (?,?,?,?)",
                   [(recording_id, s.action, s.start, s.end) for s in segments])


