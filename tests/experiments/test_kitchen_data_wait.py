"""A kitchen run waits for a data set a builder is still writing, and says how far it got.

The builder's word is on disk: each recording's ``recording.json`` (written last), and the
generator's ``kitchen-index.json`` naming the whole set (not the quick subset) at the end. A
thread here writes the set's files one by one and the index last, as the generator does.
"""

from __future__ import annotations

import json
import threading
import time

import pytest

from core.errors import ExperimentError
from core.experiments.kitchen.data import kitchen_set_progress, wait_for_kitchen_set
from core.sim.kitchen_dataset import GENERATOR_VERSION, KITCHEN_COUNTS, recording_id

IDS = [recording_id(t, i) for t, n in KITCHEN_COUNTS.items() for i in range(n)]


def _write(root, ids, quick: bool | None) -> None:
    for rid in ids:
        (root / rid).mkdir(parents=True, exist_ok=True)
        (root / rid / "recording.json").write_text("{}")
    if quick is not None:
        (root / "kitchen-index.json").write_text(json.dumps(
            {"generator": GENERATOR_VERSION, "seed": 0, "quick": quick, "recordings": ids}))


def test_the_wait_ends_when_the_whole_set_is_indexed_and_reports_the_count(tmp_path) -> None:
    _write(tmp_path, IDS[:10], quick=True)  # the quick subset is there: not complete
    assert kitchen_set_progress(tmp_path) == (10, len(IDS), False)
    seen: list[tuple[int, dict]] = []

    def build() -> None:
        for k in range(10, len(IDS), 20):
            time.sleep(0.15)
            _write(tmp_path, IDS[k:k + 20], quick=None)
        time.sleep(0.15)
        _write(tmp_path, IDS, quick=False)

    builder = threading.Thread(target=build)
    builder.start()
    wait_for_kitchen_set(tmp_path, 30.0, lambda step, m: seen.append((step, m)), poll_s=0.05)
    builder.join()
    assert kitchen_set_progress(tmp_path) == (len(IDS), len(IDS), True)
    done = [m["data_done"] for _, m in seen]
    assert done[0] == 10 and done == sorted(done) and len(set(done)) >= 3
    assert all(step == 0 and m["data_total"] == len(IDS) for step, m in seen)


def test_an_incomplete_set_fails_after_the_wait_naming_the_folder_and_count(tmp_path) -> None:
    _write(tmp_path, IDS, quick=True)  # every file, but the index is the quick subset's
    with pytest.raises(ExperimentError, match=rf"{len(IDS)} of {len(IDS)} recordings"):
        wait_for_kitchen_set(tmp_path, 0.2, poll_s=0.05)
    _write(tmp_path, IDS, quick=False)  # the full index: complete, returns at once
    t = time.monotonic()
    wait_for_kitchen_set(tmp_path, 30.0, poll_s=5.0)
    assert time.monotonic() - t < 1.0
