"""The studio's pure helpers: cursor line, learning curves, segment placement, uploads."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

from core.errors import ApprenticeError, InvalidData
from core.io.labels import Segment
from server.library import Library
from server.runs import JobRunner
from server.services import Context, recordings
from server.store import Store
from server.studio.charts import with_cursor
from server.studio.label_tab import action_list, segment_at
from server.studio.label_timeline import segment_rows


def upload_bytes(ctx: Context, name: str, content: bytes):
    """What the studio's upload button does with a file."""
    return recordings.ingest(ctx, [recordings.Incoming(name, io.BytesIO(content))])


def test_the_cursor_repeats_one_sample_and_draws_a_vertical_line() -> None:
    x, y = np.arange(5.0), np.arange(5.0) ** 2
    xs, ys, cursor = with_cursor(x, [y], 2)
    assert np.array_equal(np.unique(xs), x) and np.all(np.diff(xs) >= 0)
    assert np.array_equal(ys[xs != 2], y[x != 2])
    assert np.flatnonzero(~np.isnan(cursor)).tolist() == [2, 3]
    assert xs[2] == xs[3] == 2 and (cursor[2], cursor[3]) == (0.0, 1.0)


def test_a_new_segment_stops_at_the_next_one_of_its_action() -> None:
    segs = [Segment("pour", 10, 20), Segment("reach", 0, 30)]
    assert segment_at(segs, "pour", 5, 30, 100) == Segment("pour", 5, 10)
    assert segment_at(segs, "pour", 95, 30, 100) == Segment("pour", 95, 100)
    with pytest.raises(ApprenticeError, match="inside 'pour'"):
        segment_at(segs, "pour", 12, 5, 100)


def test_actions_list_the_tasks_own_first() -> None:
    assert action_list("peg", ["zzz", "reach", "pour"]) == [
        "reach", "insert", "withdraw", "pour", "zzz"]
    rows = segment_rows([Segment("insert", 2, 4), Segment("zzz", 0, 1)], ["reach", "insert"], 6)
    assert len(rows) == 1 and np.flatnonzero(rows[0] == 1).tolist() == [2, 3]
    assert np.isnan(rows[0][[0, 1, 4, 5]]).all()


def test_a_rejected_upload_leaves_nothing(settings, tmp_path: Path) -> None:
    with Store(tmp_path / "db.sqlite") as store:
        library = Library(store, tmp_path / "embedded", tmp_path / "uploads")
        ctx = Context(settings, store, library, JobRunner(store))
        with pytest.raises(InvalidData):
            upload_bytes(ctx, "junk.zip", b"not a zip at all")
        assert store.list_recordings()[1] == 0
        assert not any(p.is_file() for p in (tmp_path / "uploads").rglob("*"))
        assert not any(p.is_file() for p in (settings.data_dir / "staging").rglob("*"))


def test_an_upload_from_the_studio_is_listed_over_rest(settings, tmp_path: Path) -> None:
    import shutil

    from fastapi.testclient import TestClient

    from core.io import save_recording
    from server.app import create_app
    from tests.server.conftest import make_recording

    folder = save_recording(tmp_path / "made", make_recording("cup-01", "milk", frames=30))
    archive = shutil.make_archive(str(tmp_path / "cup"), "zip", Path(folder).parent,
                                  Path(folder).name)
    app = create_app(settings.replace(studio=False))
    with TestClient(app) as client:
        row = upload_bytes(app.state.context, "cup.zip", Path(archive).read_bytes())
        listed = client.get(f"/api/recordings/{row.id}").json()
        assert (listed["task"], listed["frames"], listed["source"]) == ("milk", 30, "uploaded")


def test_a_finite_range_holds_every_finite_value_and_ignores_gaps() -> None:
    from server.studio.charts import finite_range

    a = np.array([np.nan, 2.0, np.inf, 5.0])
    b = np.array([np.nan, np.nan])
    lo, hi = finite_range([a, b])
    assert np.isfinite([lo, hi]).all() and lo < 2.0 and hi > 5.0
    lo, hi = finite_range([np.array([1e-3, np.nan, 10.0, -1.0])], log=True)
    assert 0 < lo < 1e-3 and hi > 10.0
    assert finite_range([b]) == (0.0, 1.0) and finite_range([]) == (0.0, 1.0)
    lo, hi = finite_range([np.array([3.0, 3.0])])
    assert lo < 3.0 < hi
