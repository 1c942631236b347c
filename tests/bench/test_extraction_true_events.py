"""bench/extraction.py's true-events row: a recording's events from its simulation's contacts."""

from __future__ import annotations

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
