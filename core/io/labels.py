"""Action labels: the segment, the one rule for names, and the checks a set of segments obeys.

A label is an action segment ``{action, start, end}`` in frames on the frame clock, half-open:
``start <= k < end`` (DESIGN.md "Data"). Task and action names follow one rule,
:data:`NAME_PATTERN`: 1 to 64 characters, letters, digits, ``_``, ``-`` and single inner
spaces, starting and ending with a letter, digit, ``_`` or ``-`` (``"pour tea"``, ``"reach"``,
``"Grasp-2"``). The recording format, REST and the studio all check names and segments here.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

from core.errors import InvalidData

__all__ = [
    "NAME_PATTERN",
    "MAX_NAME_LENGTH",
    "Segment",
    "check_name",
    "is_valid_name",
    "check_segments",
    "segment_from_json",
]

MAX_NAME_LENGTH = 64
NAME_PATTERN = r"^[A-Za-z0-9_\-](?:[A-Za-z0-9_\-]| (?! )){0,63}(?<! )$"
"""Task and action names: see the module docstring (no leading, trailing or double space)."""
_NAME_RE = re.compile(NAME_PATTERN)


@dataclass(frozen=True)
class Segment:
    """One labelled action: frames [start, end) on the frame clock (half-open).

    Attributes:
        action: the action's name (:data:`NAME_PATTERN`).
        start: first frame of the action.
        end: one past its last frame.
    """

    action: str
    start: int
    end: int

    @property
    def length(self) -> int:
        """Frames in the segment."""
        return self.end - self.start

    def to_json(self) -> dict[str, str | int]:
        """The segment as a JSON-ready dict."""
        return {"action": self.action, "start": self.start, "end": self.end}


def is_valid_name(name: object) -> bool:
    """Whether ``name`` is a string that follows :data:`NAME_PATTERN`."""
    return isinstance(name, str) and len(name) <= MAX_NAME_LENGTH and bool(_NAME_RE.match(name))


def check_name(name: object, what: str = "name") -> str:
    """Return ``name`` if it is a valid task or action name.

    Args:
        name: the candidate.
        what: what the name is called in the message (``"action"``, ``"labels[3].action"``).

    Raises:
        InvalidData: not a string, empty, too long, or characters outside the rule.
    """
    if not is_valid_name(name):
        raise InvalidData(
            f"{what} {name!r} is not a valid name: 1-{MAX_NAME_LENGTH} letters, digits, '_', "
            "'-' or single inner spaces (like 'pour tea')")
    return name  # type: ignore[return-value]  # is_valid_name checked the type


def segment_from_json(item: object, where: str = "segment") -> Segment:
    """A segment from ``{"action", "start", "end"}`` (exactly these keys, integer frames).

    Raises:
        InvalidData: other keys, a bad name, or frames that are not integers.
    """
    if not isinstance(item, Mapping) or set(item) != {"action", "start", "end"}:
        raise InvalidData(f"{where} must be {{action, start, end}}, got {item!r}")
    action = check_name(item["action"], f"{where}.action")
    bounds = []
    for key in ("start", "end"):
        value: Any = item[key]
        if isinstance(value, bool) or not isinstance(value, int):
            raise InvalidData(f"{where}.{key} must be an integer, got {value!r}")
        bounds.append(value)
    return Segment(action, bounds[0], bounds[1])


def check_segments(segments: Iterable[Segment], frame_count: int,
                   where: str = "segment") -> list[Segment]:
    """Validate action segments: valid names, inside the recording, no overlap within an action.

    Segments of different actions may overlap (a reach inside a pour); two segments of one
    action may touch (``a.end == b.start``) but not overlap.

    Args:
        segments: the segments, in any order.
        frame_count: T, frames of the recording.
        where: how a segment is called in messages.

    Returns:
        The segments sorted by (start, action).

    Raises:
        InvalidData: naming the segment and what is wrong with it.
    """
    out = list(segments)
    for i, s in enumerate(out):
        check_name(s.action, f"{where} {i} action")
        if not 0 <= s.start < s.end <= frame_count:
            raise InvalidData(
                f"{where} {s.action!r} [{s.start}, {s.end}) must satisfy "
                f"0 <= start < end <= {frame_count} (frames, half-open)")
    by_action = sorted(out, key=lambda s: (s.action, s.start))
    for a, b in zip(by_action, by_action[1:], strict=False):
        if a.action == b.action and b.start < a.end:
            raise InvalidData(
                f"segments of {a.action!r} overlap: [{a.start}, {a.end}) and [{b.start}, {b.end})")
    return sorted(out, key=lambda s: (s.start, s.action))
