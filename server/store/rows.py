"""The rows the store returns: frozen records of recordings, models, runs and run events."""

from __future__ import annotations

import json
import sqlite3
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class RecordingRow:
    """One recording in the index; its arrays are in the folder ``path``."""

    id: str
    task: str
    source: str
    fps: float
    frames: int
    path: str
    created_at: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ModelRow:
    """A trained model: its kind (psm, phmm, dmp, aldmp), action and JSON body."""

    id: str
    kind: str
    action: str
    recordings: list[str]
    params: dict[str, Any]
    body: dict[str, Any]
    created_at: float = 0.0


@dataclass(frozen=True)
class RunRow:
    """A learning run and how far it got."""

    id: str
    experiment: str
    status: str
    config: dict[str, Any]
    created_at: float
    started_at: float | None = None
    finished_at: float | None = None
    error: str | None = None
    result: dict[str, Any] | None = None


@dataclass(frozen=True)
class RunEvent:
    """One ``on_progress`` call of a run, numbered from 1 in order.

    ``created_at`` is when it was stored (seconds since the epoch).
    """

    run_id: str
    seq: int
    step: int
    metrics: dict[str, Any]
    created_at: float = 0.0



def recording_row(r: sqlite3.Row) -> RecordingRow:
    """A ``recordings`` table row as a record."""
    return RecordingRow(r["id"], r["task"], r["source"], float(r["fps"]), int(r["frames"]),
                        r["path"], float(r["created_at"]), json.loads(r["meta"]))


def model_row(r: sqlite3.Row) -> ModelRow:
    """A ``models`` table row as a record."""
    return ModelRow(r["id"], r["kind"], r["action"], json.loads(r["recordings"]),
                    json.loads(r["params"]), json.loads(r["body"]), float(r["created_at"]))


def run_row(r: sqlite3.Row) -> RunRow:
    """A ``runs`` table row as a record."""
    return RunRow(r["id"], r["experiment"], r["status"], json.loads(r["config"]),
                  float(r["created_at"]), r["started_at"], r["finished_at"], r["error"],
                  json.loads(r["result"]) if r["result"] else None)
