"""The store's SQL schema: versioned migrations, applied in order, each in one transaction."""

from __future__ import annotations

import sqlite3

RUN_STATUSES = ("queued", "running", "done", "failed", "cancelled", "interrupted")

MIGRATIONS: tuple[str, ...] = (
    # 1: the four resources.
    """
    CREATE TABLE recordings (
        id TEXT PRIMARY KEY,
        task TEXT NOT NULL,
        source TEXT NOT NULL,
        fps REAL NOT NULL,
        frames INTEGER NOT NULL,
        path TEXT NOT NULL,
        created_at REAL NOT NULL,
        meta TEXT NOT NULL DEFAULT '{}'
    );
    CREATE TABLE labels (
        recording_id TEXT NOT NULL REFERENCES recordings(id) ON DELETE CASCADE,
        action TEXT NOT NULL,
        start INTEGER NOT NULL,
        "end" INTEGER NOT NULL,
        PRIMARY KEY (recording_id, action, start)
    );
    CREATE TABLE models (
        id TEXT PRIMARY KEY,
        kind TEXT NOT NULL,
        action TEXT NOT NULL,
        recordings TEXT NOT NULL,
        params TEXT NOT NULL,
        body TEXT NOT NULL,
        created_at REAL NOT NULL
    );
    CREATE TABLE runs (
        id TEXT PRIMARY KEY,
        experiment TEXT NOT NULL,
        status TEXT NOT NULL,
        config TEXT NOT NULL,
        created_at REAL NOT NULL,
        started_at REAL,
        finished_at REAL,
        error TEXT,
        result TEXT
    );
    """,
    # 2: progress events of runs (for SSE replay and the dashboard), and a task index.
    """
    CREATE TABLE run_events (
        run_id TEXT NOT NULL REFERENCES runs(id) ON DELETE CASCADE,
        seq INTEGER NOT NULL,
        step INTEGER NOT NULL,
        metrics TEXT NOT NULL,
        created_at REAL NOT NULL,
        PRIMARY KEY (run_id, seq)
    );
    CREATE INDEX recordings_by_task ON recordings(task, source);
    """,
)
SCHEMA_VERSION = len(MIGRATIONS)


def read_version(db: sqlite3.Connection) -> int:
    """The schema version a database file has reached (0: a new file)."""
    exists = db.execute(
        "SELECT name FROM sqlite_master WHERE type='table' AND name='schema_version'"
    ).fetchone()
    if not exists:
        return 0
    row = db.execute("SELECT MAX(version) FROM schema_version").fetchone()
    return int(row[0] or 0)

