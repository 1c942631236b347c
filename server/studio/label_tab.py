"""The Label tab: action segments of the selected recording on a timeline, edited in place.

Hotkeys ``1``-``9`` pick the N-th action (the recording's task's actions first, then any other
action in the store) and add a segment of it **from the cursor to cursor + the default length**
(clipped at the recording's end and at the next segment of the same action). A segment is
moved by its start / end numbers (or "start at cursor" / "end at cursor") and deleted with its
button. Every change is saved at once through :func:`server.services.labels.set_labels`, the
call ``PUT /api/recordings/{id}/labels`` makes; changes made over REST show up here within a second
(:meth:`LabelTab.sync`). A new action is named in "New action" (the name rule of
:mod:`core.io.labels`).

"Find actions" (:mod:`server.studio.suggestion_panel`) fills the timeline with the segments the
extraction job found, drawn as suggestions, dashed, on a row just below each action's labels
(:mod:`server.studio.suggestions`); ``A`` accepts one (it becomes a label through ``set_labels``,
like a typed one), ``X`` rejects it.

The tab is a player too: the cursor's RGB frame, a frame slider and Play (the Library's
playback, :class:`~server.studio.playback.Playback`, moves with them). On the timeline
(:mod:`server.studio.label_timeline`) a click seeks; a drag on an action's row creates a
segment over the dragged frames, or moves a segment (pressed inside it) or one of its ends
(pressed on it) (:func:`server.studio.segment_edits.drag_edit`). ``B`` begins a segment of the
picked action at the cursor and ``N`` ends it there. Every change can be undone
(``Ctrl+Z``) and redone (``Ctrl+Y``). Labels are exported and imported as JSON or CSV files
(:func:`server.services.labels.export_labels`, ``import_labels``). Segments shorter than a PSM
and a PHMM need (:data:`server.services.labels.MIN_MODEL_FRAMES`) are named in a warning.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal

import numpy as np
import viser
from viser import uplot

from core.errors import ApprenticeError
from core.io import Recording, Segment, check_name
from core.sim.kitchen import ACTIONS
from server.services import Context, labels
from server.studio import label_timeline
from server.studio.charts import Y_AXES, cursor_series, with_cursor
from server.studio.playback import Playback
from server.studio.segment_edits import History, drag_edit
from server.studio.suggestion_panel import SuggestionPanel
from server.studio.suggestions import ROW_OFFSET

__all__ = ["LabelTab", "action_list", "segment_at"]

NONE = "(no segment)"
_HOTKEYS: tuple[Literal["1", "2", "3", "4", "5", "6", "7", "8", "9"], ...] = (
    "1", "2", "3", "4", "5", "6", "7", "8", "9")


def action_list(task: str | None, stored: Sequence[str]) -> list[str]:
    """The actions to label with: the task's own first, then the others in the store."""
    own = list(ACTIONS.get(task or "", ()))
    return own + sorted(a for a in set(stored) if a not in own)


def segment_at(segments: Sequence[Segment], action: str, start: int, length: int,
               frame_count: int) -> Segment:
    """A new segment of ``action`` from ``start``, ``length`` frames long where it fits.

    Raises:
        ApprenticeError: ``start`` lies inside a segment of the same action.
    """
    end = min(frame_count, start + max(1, length))
    for s in segments:
        if s.action != action:
            continue
        if s.start <= start < s.end:
            raise ApprenticeError(f"frame {start} is inside {action!r} [{s.start}, {s.end})")
        if start < s.start < end:
            end = s.start
    return Segment(action, int(start), int(end))


class LabelTab:
    """Segment editing for the recording in the playback.

    Args:
        server: the viser server (controls go into the active GUI container).
        ctx: the server's services.
        playback: the cursor.
        status: shows a one-line message.
    """

    def __init__(self, server: viser.ViserServer, ctx: Context, playback: Playback,
                 status: Callable[[str], None]) -> None:
        self.ctx, self.playback, self.status = ctx, playback, status
        self.rec: Recording | None = None
        self.segments: list[Segment] = []
        self.actions: list[str] = []
        self.server = server
        self.history = History()
        self.begun: int | None = None
        gui = server.gui
        self.header = gui.add_markdown("*Select a recording in the Library tab.*")
        self._build_player()
        self.timeline = gui.add_uplot(*self._empty(), height=150, title=label_timeline.TITLE,
                                      legend=uplot.Legend(show=False))
        self.gesture = gui.add_text("Timeline gesture", "", visible=False)
        self.gesture.on_update(lambda _: self._on_gesture(self.gesture.value))
        label_timeline.send_timeline_script(server, self.gesture._impl.uuid)
        self.warning = gui.add_markdown("")
        self.keys = gui.add_markdown("")
        self._build_history()
        self.action = gui.add_dropdown("Action", ("reach",))
        self.length = gui.add_number("Default length", 30, min=1, step=1,
                                     hint="frames of a new segment, from the cursor")
        self.add_button = gui.add_button("Add at cursor", icon=viser.Icon.PLUS)
        with gui.add_folder("Selected segment"):
            self.chosen = gui.add_dropdown("Segment", (NONE,))
            self.start = gui.add_number("Start [frame]", 0, min=0, step=1)
            self.end = gui.add_number("End [frame, excl.]", 1, min=1, step=1)
            row = gui.add_button_group("Move", ("start at cursor", "end at cursor", "apply"))
            self.delete_button = gui.add_button("Delete segment", color="red",
                                                icon=viser.Icon.TRASH)
        self.listing = gui.add_markdown("")
        self._build_files()
        self.new_action = gui.add_text("New action", "", hint="a name of your own, then Enter")
        self.new_action.on_update(lambda _: self._name_action())
        self.extra_actions: list[str] = []
        self.panel = SuggestionPanel(gui, ctx, status, lambda: (self.rec, self.segments),
                                     self._save, self._relist)
        self.add_button.on_click(lambda _: self.add(self.action.value))
        self.delete_button.on_click(lambda _: self.delete_chosen())
        row.on_click(lambda e: self._move(e.target.value))
        self.chosen.on_update(lambda _: self._chosen_changed())
        self._commands = [gui.add_command(f"Label action {k}", hotkey=k) for k in _HOTKEYS]
        for i, command in enumerate(self._commands):
            command.on_trigger(self._hotkey(i))
        playback.on_frame(lambda k: self._draw(k))

    def _build_player(self) -> None:
        gui = self.server.gui
        self.image = gui.add_image(np.full((120, 160, 3), 235, np.uint8), label="Frame",
                                   format="jpeg", jpeg_quality=80)
        self.slider = gui.add_slider("Frame", min=0, max=1, step=1, initial_value=0,
                                     disabled=True)
        self.slider.on_update(lambda _: self.playback.seek(int(self.slider.value)))
        self.play_button = gui.add_button("Start / stop video", icon=viser.Icon.PLAYER_PLAY,
                                          hint="space")
        self.play_button.on_click(lambda _: self.playback.toggle())

    def _build_history(self) -> None:
        gui = self.server.gui
        row = gui.add_button_group("Edit", ("undo (Ctrl+Z)", "redo (Ctrl+Y)"))
        row.on_click(lambda e: self.undo() if e.target.value.startswith("undo") else self.redo())
        gui.add_command("Undo a label change", hotkey="Z", modifier="cmd/ctrl").on_trigger(
            lambda _: self.undo())
        gui.add_command("Redo a label change", hotkey="Y", modifier="cmd/ctrl").on_trigger(
            lambda _: self.redo())
        gui.add_command("Begin a segment at the cursor", hotkey="B").on_trigger(
            lambda _: self.begin())
        gui.add_command("End the segment at the cursor", hotkey="N").on_trigger(
            lambda _: self.finish())

    def _build_files(self) -> None:
        gui = self.server.gui
        with gui.add_folder("Export / import", expand_by_default=False):
            export = gui.add_button_group("Export", ("JSON", "CSV"))
            export.on_click(lambda e: self._export(e.client, e.target.value.lower()))
            self.upload = gui.add_upload_button(
                "Import a JSON or CSV file", icon=viser.Icon.UPLOAD, mime_type=".json,.csv",
                hint="replaces this recording's labels")
            self.upload.on_upload(lambda e: self._import(e.target.value.name,
                                                         e.target.value.content))

    def _hotkey(self, i: int) -> Callable[[object], None]:
        return lambda _: self.add_nth(i)

    @staticmethod
    def _empty() -> tuple[tuple[np.ndarray, ...], tuple[uplot.Series, ...]]:
        cur, _ = cursor_series()
        return ((np.zeros(2), np.full(2, np.nan), np.full(2, np.nan)),
                (uplot.Series(label="t [s]"), uplot.Series(label="-"), cur))

    # -- public ------------------------------------------------------------------------------

    def show(self, rec: Recording) -> None:
        """Edit the labels of ``rec``."""
        self.rec = rec
        self.history.clear()
        self.begun = None
        self.slider.max = max(1, rec.frame_count - 1)
        self.slider.disabled = False
        self.panel.clear()
        self.segments = labels.get_labels(self.ctx, rec.id)
        self._set_actions()
        self.header.content = f"Labels of **{rec.id}** ({rec.task}, {rec.frame_count} frames)"
        self._refresh()

    def sync(self) -> None:
        """Pick up labels changed elsewhere (REST, another studio tab) and finished searches."""
        if self.rec is None:
            return
        self.panel.poll()
        stored = labels.get_labels(self.ctx, self.rec.id)
        if stored != self.segments:
            self.segments = stored
            self._set_actions()
            self._refresh()

    def add_nth(self, i: int) -> None:
        """Hotkey ``i + 1``: add a segment of the i-th action at the cursor."""
        if i < len(self.actions):
            self.action.value = self.actions[i]
            self.add(self.actions[i])

    def add(self, action: str) -> None:
        """Add a segment of ``action`` from the cursor, ``Default length`` frames long."""
        if self.rec is None:
            self.status("Select a recording first.")
            return
        try:
            new = segment_at(self.segments, action, self.playback.frame, int(self.length.value),
                             self.rec.frame_count)
        except ApprenticeError as exc:
            self.status(f"Not added: {exc}")
            return
        if self._save([*self.segments, new]):
            self.chosen.value = _name(new)
            self.status(f"Added {action} [{new.start}, {new.end}) to {self.rec.id}.")

    def undo(self) -> None:
        """Put back the labels as they were before the last change."""
        self._restore(self.history.undo(self.segments), "Undone", "Nothing to undo.")

    def redo(self) -> None:
        """Make the last undone change again."""
        self._restore(self.history.redo(self.segments), "Redone", "Nothing to redo.")

    def begin(self) -> None:
        """Hotkey ``B``: a segment of the picked action begins at the cursor."""
        if self.rec is None:
            self.status("Select a recording first.")
            return
        self.begun = self.playback.frame
        self.status(f"{self.action.value} from frame {self.begun}: N ends it at the cursor.")

    def finish(self) -> None:
        """Hotkey ``N``: the begun segment ends at the cursor (both frames included)."""
        if self.rec is None or self.begun is None:
            self.status("Press B to begin a segment first.")
            return
        lo, hi = sorted((self.begun, self.playback.frame))
        self.begun = None
        new = Segment(self.action.value, lo, hi + 1)
        if self._save([*self.segments, new]):
            self.status(f"Added {_name(new)}.")

    def drag(self, action: str, f0: int, f1: int) -> None:
        """A drag on ``action``'s row from frame ``f0`` to ``f1`` (what the mouse does)."""
        if self.rec is None:
            return
        grab = max(1, self.rec.frame_count // 100)
        try:
            edited, what = drag_edit(self.segments, action, f0, f1, self.rec.frame_count, grab)
        except ApprenticeError as exc:
            self.status(f"Not changed: {exc}")
            return
        if self._save(edited):
            self.status(f"{what}.")

    def delete_chosen(self) -> None:
        """Delete the segment picked in the dropdown."""
        seg = self._chosen()
        if seg is not None and self._save([s for s in self.segments if s != seg]):
            self.status(f"Deleted {_name(seg)}.")

    # -- internals ---------------------------------------------------------------------------

    def _relist(self) -> None:
        """The action list and every drawing, after the suggestions changed."""
        self._set_actions()
        self._refresh()

    def _name_action(self) -> None:
        name = self.new_action.value.strip()
        if not name:
            return
        try:
            check_name(name, "action")
        except ApprenticeError as exc:
            self.status(str(exc))
            return
        if name not in self.extra_actions:
            self.extra_actions.append(name)
        self._set_actions()
        self.action.value = name
        self.new_action.value = ""
        self.status(f"Action {name!r} added: pick it and press Add at cursor.")

    def _set_actions(self) -> None:
        used = (labels.actions(self.ctx) + [s.action for s in self.segments] + self.extra_actions
                + [s.segment.action for s in self.panel.suggestions.pending])
        self.actions = action_list(self.rec.task if self.rec else None, used)
        if tuple(self.action.options) != tuple(self.actions) and self.actions:
            self.action.options = self.actions
        keys = [f"`{k}` {a}" for k, a in zip(_HOTKEYS, self.actions, strict=False)]
        self.keys.content = (
            "Hotkeys: " + " · ".join(keys) + " — add from the cursor; `B` begins and `N` ends "
            "a segment of the picked action; `Ctrl+Z` / `Ctrl+Y` undo / redo; `space` "
            "play/pause, `←` `→` step. On the timeline: click to seek, drag on a row to add, "
            "drag a bar to move it, drag its end to resize it.")
        for k, command in enumerate(self._commands):
            command.label = (f"Label '{self.actions[k]}' at the cursor"
                             if k < len(self.actions) else f"Label action {k + 1}")

    def _save(self, segments: list[Segment], remember: bool = True) -> bool:
        assert self.rec is not None
        before = self.segments
        try:
            self.segments = labels.set_labels(self.ctx, self.rec.id, segments)
        except ApprenticeError as exc:
            self.status(f"Not saved: {exc}")
            return False
        if remember and self.segments != before:
            self.history.record(before)
        self._set_actions()
        self._refresh()
        return True

    def _restore(self, segments: list[Segment] | None, done: str, nothing: str) -> None:
        if self.rec is None or segments is None:
            self.status(nothing)
            return
        if self._save(segments, remember=False):
            self.status(f"{done}: {len(segments)} segments in {self.rec.id}.")

    def _on_gesture(self, value: str) -> None:
        rec = self.rec
        if rec is None or not value or not self.actions:
            return
        try:
            g = label_timeline.read_gesture(value, rec.frame_count, len(self.actions))
        except ApprenticeError as exc:
            self.status(str(exc))
            return
        if g.kind == "click":
            self.playback.seek(g.f0)
        else:
            self.action.value = self.actions[g.row]
            self.drag(self.actions[g.row], g.f0, g.f1)

    def _export(self, client: viser.ClientHandle | None, fmt: str) -> None:
        if self.rec is None or client is None:
            self.status("Select a recording first.")
            return
        text = labels.export_labels(self.ctx, self.rec.id, fmt)
        client.send_file_download(f"{self.rec.id}-labels.{fmt}", text.encode(),
                                  save_immediately=True)
        self.status(f"Exported {len(self.segments)} segments of {self.rec.id} as {fmt}.")

    def _import(self, name: str, content: bytes) -> None:
        if self.rec is None:
            self.status("Select a recording first.")
            return
        fmt = name.rpartition(".")[2].lower()
        before = self.segments
        try:
            self.segments = labels.import_labels(self.ctx, self.rec.id, content, fmt)
        except ApprenticeError as exc:
            self.status(f"Not imported from {name}: {exc}")
            return
        self.history.record(before)
        self._set_actions()
        self._refresh()
        self.status(f"Imported {len(self.segments)} segments from {name}.")

    def _refresh(self) -> None:
        names = tuple(_name(s) for s in self.segments) or (NONE,)
        if tuple(self.chosen.options) != names:
            self.chosen.options = names
        self.listing.content = "\n".join(
            f"- **{s.action}** [{s.start}, {s.end}) · {(s.end - s.start) / self.rec.fps:.2f} s"
            for s in self.segments) if self.segments and self.rec else "*No segments yet.*"
        self._chosen_changed()
        short = labels.too_short(self.segments)
        self.warning.content = ("**Too short to train on** (a PSM and a PHMM need at least "
                                f"{labels.MIN_MODEL_FRAMES} frames): "
                                + ", ".join(f"{_name(s)} ({s.length})" for s in short)
                                if short else "")
        self._draw_axes()

    def _draw_axes(self) -> None:
        rec = self.rec
        cur, scales = cursor_series()
        n = max(1, len(self.actions))
        if rec is not None:
            scales = {**scales, **label_timeline.scales(rec.frame_count, rec.fps, n)}
        names = uplot.Axis(size=Y_AXES[1]["size"], splits=tuple(float(i) for i in range(n)),
                           values=tuple(self.actions) or ("",), font="11px sans-serif")
        pending = self.panel.suggestions.pending
        bars = label_timeline.bar_series(self.segments, pending, self.actions)
        with self.server.atomic():
            height = 90 + 20 * n  # 20 px a row: names stay apart with many actions
            if self.timeline.height != height:
                self.timeline.height = height
            self.timeline.series = (uplot.Series(label="t [s]"), *bars, cur)
            self.timeline.scales = scales
            self.timeline.axes = (uplot.Axis(label="t [s]"), names)
            self._draw(self.playback.frame)

    def _draw(self, k: int) -> None:
        rec = self.rec
        if rec is None or self.playback.rec is not rec:
            return
        if int(self.slider.value) != k:
            self.slider.value = k
        self.image.image = self.playback.image.image
        tf = np.arange(rec.frame_count) / rec.fps
        rows = label_timeline.segment_rows(self.segments, self.actions, rec.frame_count)
        rows += label_timeline.segment_rows([s.segment for s in self.panel.suggestions.pending],
                                            self.actions, rec.frame_count, ROW_OFFSET)
        self.timeline.data = with_cursor(tf, rows, k)

    def _chosen(self) -> Segment | None:
        return next((s for s in self.segments if _name(s) == self.chosen.value), None)

    def _chosen_changed(self) -> None:
        seg = self._chosen()
        if seg is not None:
            self.start.value, self.end.value = seg.start, seg.end

    def _move(self, what: str) -> None:
        seg = self._chosen()
        if seg is None:
            self.status("Pick a segment first.")
            return
        start, end = int(self.start.value), int(self.end.value)
        if what == "start at cursor":
            start = self.playback.frame
        elif what == "end at cursor":
            end = self.playback.frame + 1
        moved = Segment(seg.action, start, end)
        if self._save([s for s in self.segments if s != seg] + [moved]):
            self.chosen.value = _name(moved)
            self.status(f"Moved {seg.action} to [{start}, {end}).")


def _name(s: Segment) -> str:
    return f"{s.action} [{s.start}, {s.end})"
