from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from core.errors import NotFound, StoreError
from core.io.labels import Segment
from server.store import MIGRATIONS, SCHEMA_VERSION, RecordingRow, Store


def _recording(i: int, task: str = "milk") -> RecordingRow:
    return RecordingRow(id=f"rec{i:03d}", task=task, source="generated", fps=30.0, frames=100 + i,
                        path=f"/data/rec{i:03d}", meta={"seed": i})


def test_data_survives_close_and_reopen(tmp_path: Path) -> None:
    db = tmp_path / "s.sqlite3"
    with Store(db) as store:
        for i in range(3):
            store.add_recording(_recording(i, task="milk" if i < 2 else "peg"))
        store.set_labels("rec001", [Segment("reach", 0, 10), Segment("pour", 10, 50)])
        store.add_run("run1", "via-point", {"seed": 3})
        store.update_run("run1", status="done", result={"cost": [3.0, 1.0]})
        store.add_run_event("run1", 0, {"cost": 3.0})
        store.add_run_event("run1", 1, {"cost": 1.0})
    with Store(db) as store:
        rows, total = store.list_recordings(task="milk")
        assert total == 2 and [r.id for r in rows] == ["rec000", "rec001"]
        assert store.get_recording("rec002").meta == {"seed": 2}
        assert store.get_labels("rec001") == [Segment("reach", 0, 10), Segment("pour", 10, 50)]
        run = store.get_run("run1")
        assert run.status == "done" and run.result == {"cost": [3.0, 1.0]}
        assert [e.seq for e in store.run_events("run1")] == [1, 2]
        assert [e.metrics["cost"] for e in store.run_events("run1", after=1)] == [1.0]


def test_wal_mode_is_on(tmp_path: Path) -> None:
    with Store(tmp_path / "s.sqlite3") as store:
        assert store._db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"


def test_migration_from_version_1_keeps_the_data(tmp_path: Path) -> None:
    db = tmp_path / "old.sqlite3"
    # A file as version 1 of Apprentice left it: only the first migration applied.
    con = sqlite3.connect(db)
    con.executescript(MIGRATIONS[0])
    con.execute("CREATE TABLE schema_version (version INTEGER)")
    con.execute("INSERT INTO schema_version VALUES (1)")
    con.execute("INSERT INTO recordings VALUES ('old', 'box', 'uploaded', 30, 9, '/x', 1.0, '{}')")
    con.execute("INSERT INTO runs (id, experiment, status, config, created_at) "
                "VALUES ('r', 'liquid', 'done', '{}', 1.0)")
    con.commit()
    con.close()
    with Store(db) as store:
        assert store.version == SCHEMA_VERSION == 2
        assert store.get_recording("old").task == "box"
        store.add_run_event("r", 0, {"cost": 1.5})  # the table migration 2 added
        assert store.run_events("r")[0].metrics == {"cost": 1.5}


def test_a_newer_file_is_refused(tmp_path: Path) -> None:
    db = tmp_path / "new.sqlite3"
    Store(db).close()
    con = sqlite3.connect(db)
    con.execute("UPDATE schema_version SET version = 99")
    con.commit()
    con.close()
    with pytest.raises(StoreError, match="schema version 99"):
        Store(db)


def test_deleting_a_recording_deletes_its_labels(tmp_path: Path) -> None:
    with Store(tmp_path / "s.sqlite3") as store:
        store.add_recording(_recording(1))
        store.set_labels("rec001", [Segment("reach", 0, 5)])
        store.delete_recording("rec001")
        with pytest.raises(NotFound, match="rec001"):
            store.get_labels("rec001")
        assert store._db.execute("SELECT COUNT(*) FROM labels").fetchone()[0] == 0


def test_unfinished_runs_are_marked_interrupted(tmp_path: Path) -> None:
    db = tmp_path / "s.sqlite3"
    with Store(db) as store:
        store.add_run("a", "liquid", {})
        store.add_run("b", "liquid", {})
        store.update_run("b", status="running")
        store.add_run("c", "liquid", {})
        store.update_run("c", status="done")
    with Store(db) as store:
        assert sorted(store.mark_interrupted()) == ["a", "b"]
        assert {r.id: r.status for r in store.list_runs()} == {
            "a": "interrupted", "b": "interrupted", "c": "done"}


def test_bad_status_and_missing_things_are_errors(tmp_path: Path) -> None:
    with Store(tmp_path / "s.sqlite3") as store:
        store.add_run("a", "liquid", {})
        with pytest.raises(StoreError, match="'finished'"):
            store.update_run("a", status="finished")
        with pytest.raises(NotFound, match="nope"):
            store.get_run("nope")
        with pytest.raises(NotFound, match="nope"):
            store.delete_recording("nope")


def test_an_unwritable_folder_is_a_store_error(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(StoreError, match="cannot open the store"):
        Store(blocker / "sub" / "s.sqlite3")
