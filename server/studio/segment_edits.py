"""Editing segments on the Label tab's timeline: what a drag does, and the undo history.

Pure functions over :class:`core.io.Segment` lists. A drag on an action's row that starts
off its segments creates one over the dragged frames; one that starts on a segment's edge
(within ``grab`` frames) moves that edge; one that starts inside a segment moves it whole.
:class:`History` keeps the states before each change for undo and redo.
"""

from __future__ import annotations

from collections.abc import Sequence

from core.errors import ApprenticeError
from core.io import Segment

__all__ = ["drag_edit", "History"]


def drag_edit(segments: Sequence[Segment], action: str, f0: int, f1: int, frame_count: int,
              grab: int) -> tuple[list[Segment], str]:
    """The segments after a drag from frame ``f0`` to frame ``f1`` on ``action``'s row.

    Args:
        segments: the recording's segments.
        action: the row's action.
        f0: frame under the pointer when pressed, 0 <= f0 < T.
        f1: frame under the pointer when released, 0 <= f1 < T.
        frame_count: T.
        grab: how near an edge [frames] a press takes that edge.

    Returns:
        The new segments and a sentence saying what changed. A new segment covers the
        dragged frames, both ends included: ``[min(f0, f1), max(f0, f1) + 1)``.

    Raises:
        ApprenticeError: the result would overlap another segment of the action.
    """
    f0, f1 = (int(min(max(f, 0), frame_count - 1)) for f in (f0, f1))
    own = [s for s in segments if s.action == action]
    hit = _hit(own, f0, grab)
    if hit is None:
        new = Segment(action, min(f0, f1), max(f0, f1) + 1)
        what = f"Added {_name(new)}"
    elif abs(f0 - hit.start) <= grab and abs(f0 - hit.start) <= abs(f0 - (hit.end - 1)):
        new = Segment(action, min(f1, hit.end - 1), hit.end)
        what = f"Resized {_name(hit)} to {_name(new)}"
    elif abs(f0 - (hit.end - 1)) <= grab:
        new = Segment(action, hit.start, max(f1, hit.start) + 1)
        what = f"Resized {_name(hit)} to {_name(new)}"
    else:
        shift = min(max(f1 - f0, -hit.start), frame_count - hit.end)
        new = Segment(action, hit.start + shift, hit.end + shift)
        what = f"Moved {_name(hit)} to {_name(new)}"
    rest = [s for s in segments if s != hit]
    for s in rest:
        if s.action == action and s.start < new.end and new.start < s.end:
            raise ApprenticeError(f"{_name(new)} would overlap {_name(s)}")
    return [*rest, new], what


def _hit(own: Sequence[Segment], f: int, grab: int) -> Segment | None:
    """The segment under frame ``f`` (its edges widened by ``grab``), the nearest first."""
    near = [s for s in own if s.start - grab <= f <= s.end - 1 + grab]
    inside = [s for s in near if s.start <= f < s.end]
    ranked = inside or sorted(near, key=lambda s: min(abs(f - s.start), abs(f - s.end + 1)))
    return ranked[0] if ranked else None


def _name(s: Segment) -> str:
    return f"{s.action} [{s.start}, {s.end})"


class History:
    """Undo and redo over whole label states (one recording's segments).

    Args:
        limit: the most states kept for undo.
    """

    def __init__(self, limit: int = 200) -> None:
        self.limit = limit
        self._done: list[tuple[Segment, ...]] = []
        self._undone: list[tuple[Segment, ...]] = []

    def record(self, before: Sequence[Segment]) -> None:
        """Remember the state before a change; a new change forgets what was undone."""
        self._done.append(tuple(before))
        del self._done[:-self.limit]
        self._undone.clear()

    def undo(self, current: Sequence[Segment]) -> list[Segment] | None:
        """The state before the last change (None: nothing to undo)."""
        if not self._done:
            return None
        self._undone.append(tuple(current))
        return list(self._done.pop())

    def redo(self, current: Sequence[Segment]) -> list[Segment] | None:
        """The state the last undo left (None: nothing to redo)."""
        if not self._undone:
            return None
        self._done.append(tuple(current))
        return list(self._undone.pop())

    def clear(self) -> None:
        """Forget every state (another recording is shown)."""
        self._done.clear()
        self._undone.clear()
