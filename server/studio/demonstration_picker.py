"""The Learn tab's choice of a demonstration: one of the library's recordings, one segment.

The segment is one of the recording's labelled action segments or the whole recording; the
run's config gets ``demonstration: {recording, start, end}`` (the server checks that the
experiment can learn from it before queueing). "(built-in)" keeps the experiment's own
example.
"""

from __future__ import annotations

from collections.abc import Callable

import viser

from core.errors import ApprenticeError
from core.io import Recording, Segment
from server.services import Context, labels, recordings

__all__ = ["BUILTIN", "WHOLE", "DemonstrationPicker", "segment_choices"]

BUILTIN = "(built-in)"
WHOLE = "whole recording"
_LIST_LIMIT = 500


def segment_choices(segments: list[Segment], frame_count: int) -> dict[str, Segment]:
    """Dropdown label -> segment: the whole recording first, then each labelled segment."""
    out = {f"{WHOLE} [0, {frame_count})": Segment("whole", 0, frame_count)}
    for s in segments:
        out[f"{s.action} [{s.start}, {s.end})"] = s
    return out


class DemonstrationPicker:
    """Recording and segment dropdowns.

    Args:
        server: the viser server (controls go into the active GUI container).
        ctx: the server's services.
        on_pick: called with the recording and segment picked (None, None for built-in).
        status: shows a one-line message.
    """

    def __init__(self, server: viser.ViserServer, ctx: Context,
                 on_pick: Callable[[Recording | None, Segment | None], None],
                 status: Callable[[str], None]) -> None:
        self.ctx, self.on_pick, self.status = ctx, on_pick, status
        gui = server.gui
        self.folder = gui.add_folder("Demonstration")
        with self.folder:
            self.recording = gui.add_dropdown("Recording", (BUILTIN,),
                                              hint="a recording of the library to imitate")
            self.segment = gui.add_dropdown("Segment", (WHOLE,),
                                            hint="one of its labelled segments, or all of it")
            self.info = gui.add_markdown("*The experiment's built-in demonstration.*")
        self._choices: dict[str, Segment] = {}
        self._listed: tuple[str, ...] = ()
        self.recording.on_update(lambda _: self._recording_changed())
        self.segment.on_update(lambda _: self._segment_changed())
        self.sync()

    def sync(self) -> None:
        """Offer the recordings the library holds now."""
        ids = tuple(r.id for r in recordings.page(self.ctx, limit=_LIST_LIMIT).rows)
        if ids != self._listed:
            self._listed = ids
            self.recording.options = (BUILTIN, *ids)

    def value(self) -> dict[str, object] | None:
        """The config's ``demonstration`` ({recording, start, end}), or None for built-in."""
        if self.recording.value == BUILTIN or self.segment.value not in self._choices:
            return None
        seg = self._choices[self.segment.value]
        return {"recording": self.recording.value, "start": seg.start, "end": seg.end}

    def _recording_changed(self) -> None:
        rid = self.recording.value
        if rid == BUILTIN:
            self._choices = {}
            self.segment.options = (WHOLE,)
            self.info.content = "*The experiment's built-in demonstration.*"
            self.on_pick(None, None)
            return
        try:
            rec = recordings.load(self.ctx, rid)
            segments = labels.get_labels(self.ctx, rid)
        except ApprenticeError as exc:
            self.status(f"Demonstration not loaded: {exc}")
            return
        self._choices = segment_choices(segments, rec.frame_count)
        self.segment.options = tuple(self._choices)
        self._segment_changed()

    def _segment_changed(self) -> None:
        if self.recording.value == BUILTIN or self.segment.value not in self._choices:
            return
        try:
            rec = recordings.load(self.ctx, self.recording.value)
        except ApprenticeError as exc:
            self.status(f"Demonstration not loaded: {exc}")
            return
        seg = self._choices[self.segment.value]
        seconds = (seg.end - seg.start) / rec.fps
        self.info.content = (f"**{rec.id}** ({rec.task}): frames [{seg.start}, {seg.end}), "
                             f"{seconds:.1f} s")
        self.on_pick(rec, seg)
