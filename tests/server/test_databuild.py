"""The first-start data build: a real generator process, indexed as it arrives."""

from __future__ import annotations

import time
from pathlib import Path

from core.motion.examples import MOTION_EXAMPLES
from server.databuild import BuildPlan, DataBuilder, dataset_complete
from server.library import Library
from server.store import Store


def test_builder_renders_and_indexes_recordings(tmp_path: Path) -> None:
    out = tmp_path / "recordings"
    with Store(tmp_path / "s.sqlite3") as store:
        library = Library(store, out, tmp_path / "uploads")
        plan = BuildPlan(stages=(("--tasks", "box", "--count", "1"),), kitchen=("box-000",))
        builder = DataBuilder(out, library, tmp_path / "log.txt", plan)
        builder.start()
        deadline = time.monotonic() + 240
        while builder.status != "done" and time.monotonic() < deadline:
            assert not builder.status.startswith("failed"), (tmp_path / "log.txt").read_text()
            time.sleep(0.5)
        builder.stop()
        assert builder.status == "done"
        rows, total = store.list_recordings(task="box")
        assert total == 1 and rows[0].task == "box" and rows[0].frames > 30
        assert [s.action for s in store.get_labels(rows[0].id)] == ["reach", "open", "withdraw"]
        motion = {r.id: r for r in store.list_recordings(limit=100)[0] if r.id.startswith("mocap")}
        assert set(motion) == {e.id for e in MOTION_EXAMPLES}  # the clips, indexed, labelled
        assert [s.action for s in store.get_labels("mocap-kick")] == ["step", "kick"]
    assert not dataset_complete(out)  # one recording is not the whole set
