"""bench/extraction.py's event rows: events from, or corrected by, the simulated contacts."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from core.errors import InvalidData
from core.io import Recording
from tests.bench.loading import load_bench

_bench = load_bench("extraction", beside=True)

T = 60


def _recording(contacts: np.ndarray | None) -> Recording:
    return Recording(id="sim-1", task="milk", source="generated", fps=30.0, frame_count=T,
                     events=np.ones(T, np.uint8), gt_contacts=contacts)


def test_true_events_mark_where_a_lasting_contact_starts_and_ends_and_nothing_else() -> None:
    contacts = np.zeros((T, 2), np.uint8)
    contacts[10:30, 0] = 1  # a grasp of 20 frames
    contacts[45, 1] = 1  # a one-frame touch: noise the vision's evaluation filters out
    events = _bench.with_true_events(_recording(contacts)).events
    assert events.shape == (T,) and events.dtype == np.uint8
    assert np.flatnonzero(events).tolist() == [10, 30]


def test_a_recording_without_simulated_contacts_is_refused_by_name() -> None:
    with pytest.raises(InvalidData, match="sim-1"):
        _bench.with_true_events(_recording(None))


def _vision_recording(found: list[int]) -> Recording:
    contacts = np.zeros((T, 1), np.uint8)
    contacts[10:30, 0] = 1  # true changes at 10 and 30
    events = np.zeros(T, np.uint8)
    events[found] = 1
    return Recording(id="sim-2", task="milk", source="generated", fps=30.0, frame_count=T,
                     events=events, gt_contacts=contacts)


def test_dropping_false_events_keeps_exactly_those_within_the_tolerance_of_a_true_change() -> None:
    rec = _vision_recording([7, 12, 20, 33, 34, 50])  # 7 (3 early) and 33 (3 late) are right
    out = _bench.with_corrected_events(rec, drop_false=True, add_missed=False).events
    assert np.flatnonzero(out).tolist() == [7, 12, 33]
    assert np.flatnonzero(rec.events).tolist() == [7, 12, 20, 33, 34, 50]  # input untouched


def test_adding_missed_events_adds_only_the_true_changes_no_event_is_near() -> None:
    rec = _vision_recording([6, 50])  # 6 is 4 frames from 10: too far; nothing near 30
    out = _bench.with_corrected_events(rec, drop_false=False, add_missed=True).events
    assert np.flatnonzero(out).tolist() == [6, 10, 30, 50]
    both = _bench.with_corrected_events(rec, drop_false=True, add_missed=True).events
    assert np.flatnonzero(both).tolist() == [10, 30]
    near = _bench.with_corrected_events(_vision_recording([13, 27]), False, True).events
    assert np.flatnonzero(near).tolist() == [13, 27]  # both within 3 frames: nothing added


def test_correcting_a_recording_without_events_or_without_true_changes() -> None:
    silent = _bench.with_corrected_events(_vision_recording([]), True, True).events
    assert np.flatnonzero(silent).tolist() == [10, 30]
    still = replace(_vision_recording([5, 40]), gt_contacts=np.zeros((T, 1), np.uint8))
    assert not _bench.with_corrected_events(still, True, False).events.any()
    assert np.flatnonzero(_bench.with_corrected_events(still, False, True).events).tolist() == [
        5, 40]


def test_correcting_needs_events_and_simulated_contacts() -> None:
    with pytest.raises(InvalidData, match="sim-1"):
        _bench.with_corrected_events(_recording(None), True, False)
    rec = Recording(id="sim-3", task="milk", source="generated", fps=30.0, frame_count=T,
                    gt_contacts=np.zeros((T, 1), np.uint8))
    with pytest.raises(InvalidData, match="sim-3.*no events"):
        _bench.with_corrected_events(rec, True, False)
