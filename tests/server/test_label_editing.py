"""The Label tab's timeline editing: what a drag does, undo/redo, the mouse's message."""

from __future__ import annotations

import json

import pytest

from core.errors import ApprenticeError, InvalidData
from core.io import Segment
from server.studio.label_timeline import read_gesture, y_range
from server.studio.segment_edits import History, drag_edit

POUR = Segment("pour", 100, 140)


def test_a_drag_off_the_segments_adds_one_over_the_dragged_frames() -> None:
    for f0, f1 in ((10, 30), (30, 10)):
        segs, what = drag_edit([POUR], "pour", f0, f1, 300, grab=3)
        assert Segment("pour", 10, 31) in segs and POUR in segs and "Added" in what
    # another action's bar under the pointer does not matter
    segs, _ = drag_edit([POUR], "reach", 110, 120, 300, grab=3)
    assert segs == [POUR, Segment("reach", 110, 121)]


def test_a_drag_from_an_edge_resizes_and_from_inside_moves() -> None:
    assert drag_edit([POUR], "pour", 101, 90, 300, grab=3)[0] == [Segment("pour", 90, 140)]
    assert drag_edit([POUR], "pour", 139, 160, 300, grab=3)[0] == [Segment("pour", 100, 161)]
    assert drag_edit([POUR], "pour", 120, 130, 300, grab=3)[0] == [Segment("pour", 110, 150)]
    # moved against the recording's end, it stops there with its length
    assert drag_edit([POUR], "pour", 120, 299, 300, grab=3)[0] == [Segment("pour", 260, 300)]


def test_a_drag_onto_another_segment_of_the_action_is_refused() -> None:
    with pytest.raises(ApprenticeError, match="overlap"):
        drag_edit([POUR, Segment("pour", 200, 220)], "pour", 120, 190, 300, grab=3)


def test_undo_and_redo_walk_the_states_and_a_new_change_forgets_the_redo() -> None:
    h, a, b, c = History(), [], [POUR], [POUR, Segment("reach", 0, 5)]
    h.record(a)
    h.record(b)
    assert h.undo(c) == b and h.undo(b) == a and h.undo(a) is None
    assert h.redo(a) == b and h.redo(b) == c and h.redo(c) is None
    assert h.undo(c) == b
    h.record(b)
    assert h.redo(b) is None


def test_the_mouse_message_maps_to_frames_and_rows() -> None:
    lo, hi = y_range(3)
    y_of_row = lambda r: (hi - r) / (hi - lo)  # noqa: E731  fraction from the top
    msg = json.dumps({"id": "1", "kind": "drag", "x0": 0.25, "y0": y_of_row(2), "x1": 0.5,
                      "y1": 0.0})
    g = read_gesture(msg, 101, 3)
    assert (g.kind, g.f0, g.f1, g.row) == ("drag", 25, 50, 2)
    assert read_gesture(msg.replace("0.25", "-3"), 101, 3).f0 == 0  # clamped
    for bad in ("", "{}", '{"kind": "wipe", "x0": 0, "y0": 0, "x1": 0}', "x" * 1000):
        with pytest.raises(InvalidData):
            read_gesture(bad, 101, 3)
