"""Suggested segments of the Label tab: what "Find actions" found, waiting to be accepted.

Pure state over the service's result (:mod:`server.services.extractions`): the pending
suggestions in time order and which one is current. The timeline draws each of them dashed,
:data:`ROW_OFFSET` below its action's labels (:mod:`server.studio.label_timeline`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from core.io import Segment

__all__ = ["Suggestion", "Suggestions", "ROW_OFFSET"]

ROW_OFFSET = 0.38
"""How far below its action's label row a suggestion is drawn (in rows)."""


@dataclass(frozen=True)
class Suggestion:
    """One found segment with its scores.

    Attributes:
        segment: the action and its frames [start, end).
        psm_log_likelihood: L* of the window [nats].
        phmm_log_likelihood: the PHMM log-likelihood at theta [nats].
        theta: the estimated object position [m].
    """

    segment: Segment
    psm_log_likelihood: float
    phmm_log_likelihood: float
    theta: tuple[float, ...]

    @classmethod
    def from_json(cls, item: Mapping[str, Any]) -> Suggestion:
        """One entry of an extraction's ``segments``."""
        return cls(Segment(str(item["action"]), int(item["start"]), int(item["end"])),
                   float(item["psm_log_likelihood"]), float(item["phmm_log_likelihood"]),
                   tuple(float(v) for v in item["theta"]))

    @property
    def name(self) -> str:
        """How the suggestion is listed: ``reach [12, 40)``."""
        s = self.segment
        return f"{s.action} [{s.start}, {s.end})"


class Suggestions:
    """The pending suggestions of one recording, in time order; the first is current."""

    def __init__(self) -> None:
        self.pending: list[Suggestion] = []
        self.current = 0

    def set(self, found: Sequence[Mapping[str, Any]], labels: Sequence[Segment]) -> None:
        """Replace the pending suggestions by ``found``, leaving out what is labelled already."""
        items = [Suggestion.from_json(f) for f in found]
        self.pending = sorted((s for s in items if s.segment not in labels),
                              key=lambda s: (s.segment.start, s.segment.action))
        self.current = 0

    def clear(self) -> None:
        """Drop every suggestion."""
        self.pending, self.current = [], 0

    def chosen(self) -> Suggestion | None:
        """The current suggestion, if any."""
        return self.pending[self.current] if self.pending else None

    def choose(self, name: str) -> None:
        """Make the suggestion listed as ``name`` current (unknown names are ignored)."""
        names = [s.name for s in self.pending]
        if name in names:
            self.current = names.index(name)

    def take(self) -> Suggestion | None:
        """Remove the current suggestion and return it; the next one becomes current."""
        chosen = self.chosen()
        if chosen is not None:
            del self.pending[self.current]
            self.current = min(self.current, max(0, len(self.pending) - 1))
        return chosen
