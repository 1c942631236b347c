"""The Label tab: action segments of the selected recording on a timeline, edited in place.

Hotkeys ``1``-``9`` pick the N-th action (the recording's task's actions first, then any other
action in the store) and add a segment of it **from the cursor to cursor + the default length**
(clipped at the recording's end and at the next segment of the same action). A segment is
moved by its start / end numbers (or "start at cursor" / "end at cursor") and deleted with its
button. Every change is saved at once through :func:`server.services.labels.set_labels`, the
call ``PUT /api/recordings/{id}/labels`` makes; changes made over REST show up here within a second
(:meth:`LabelTab.sync`). A new action is named in "New action" (the name rule of
:mod:`core.io.labels`).

"Find actions" asks :func:`server.services.extractions.start` (the job ``POST /api/extractions``
runs) for every action that has a trained PSM and PHMM; when the job is done the found segments
are drawn as suggestions, dashed, on a row just below each action's labels
(:mod:`server.studio.suggestions`). Hotkey ``A`` accepts the current suggestion (it becomes a
label through ``set_labels``, like a typed one), ``X`` rejects it; the next one becomes current.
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
from server.services import Context, extractions, labels
from server.studio.charts import COLORS, Y_AXES, cursor_series, with_cursor
from server.studio.playback import Playback
from server.studio.suggestions import ROW_OFFSET, Suggestions

__all__ = ["LabelTab", "action_list", "segment_at", "timeline_rows"]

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


def timeline_rows(segments: Sequence[Segment], actions: Sequence[str], frame_count: int
                  ) -> list[np.ndarray]:
    """One row per action: its row index over the frames it covers, NaN elsewhere."""
    rows = []
    for i, action in enumerate(actions):
        row = np.full(frame_count, np.nan)
        for s in segments:
            if s.action == action:
                row[s.start:s.end] = i
        rows.append(row)
    return rows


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
        gui = server.gui
        self.header = gui.add_markdown("*Select a recording in the Library tab.*")
        self.timeline = gui.add_uplot(*self._empty(), height=130, title="Action segments")
        self.keys = gui.add_markdown("")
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
        self.new_action = gui.add_text("New action", "", hint="a name of your own, then Enter")
        self.new_action.on_update(lambda _: self._name_action())
        with gui.add_folder("Suggested segments"):
            self.find_button = gui.add_button("Find actions", icon=viser.Icon.SEARCH)
            self.found_info = gui.add_markdown("")
            self.suggestion = gui.add_dropdown("Suggestion", (NONE,))
            verdict = gui.add_button_group("Suggested", ("accept (A)", "reject (X)"))
        self.suggestions = Suggestions()
        self.job_id: str | None = None
        self.extra_actions: list[str] = []
        self.find_button.on_click(lambda _: self.find())
        verdict.on_click(lambda e: self.accept() if e.target.value.startswith("accept")
                         else self.reject())
        self.suggestion.on_update(lambda _: self.suggestions.choose(self.suggestion.value))
        gui.add_command("Accept the suggested segment", hotkey="A").on_trigger(
            lambda _: self.accept())
        gui.add_command("Reject the suggested segment", hotkey="X").on_trigger(
            lambda _: self.reject())
        self.add_button.on_click(lambda _: self.add(self.action.value))
        self.delete_button.on_click(lambda _: self.delete_chosen())
        row.on_click(lambda e: self._move(e.target.value))
        self.chosen.on_update(lambda _: self._chosen_changed())
        self._commands = [gui.add_command(f"Label action {k}", hotkey=k) for k in _HOTKEYS]
        for i, command in enumerate(self._commands):
            command.on_trigger(self._hotkey(i))
        playback.on_frame(lambda k: self._draw(k))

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
        self.job_id = None
        self.suggestions.clear()
        self.found_info.content = ""
        self.segments = labels.get_labels(self.ctx, rec.id)
        self._set_actions()
        self.header.content = f"Labels of **{rec.id}** ({rec.task}, {rec.frame_count} frames)"
        self._refresh()

    def sync(self) -> None:
        """Pick up labels changed elsewhere (REST, another studio tab) and finished searches."""
        if self.rec is None:
            return
        self._poll()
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

    def delete_chosen(self) -> None:
        """Delete the segment picked in the dropdown."""
        seg = self._chosen()
        if seg is not None and self._save([s for s in self.segments if s != seg]):
            self.status(f"Deleted {_name(seg)}.")

    def find(self) -> None:
        """Start a search for every action with a trained PSM and PHMM in this recording."""
        if self.rec is None:
            self.status("Select a recording first.")
            return
        names = extractions.actions_with_models(self.ctx)
        if not names:
            self.status("No action has both a PSM and a PHMM yet: train them in Models.")
            return
        try:
            job = extractions.start(self.ctx, self.rec.id, actions=names)
        except ApprenticeError as exc:
            self.status(f"Cannot search: {exc}")
            return
        self.job_id = job.id
        self.found_info.content = f"*Searching for {', '.join(names)} ...*"
        self.status(f"Finding {', '.join(names)} in {self.rec.id}.")

    def accept(self) -> None:
        """Hotkey ``A``: the current suggestion becomes a label (as a typed one does)."""
        chosen = self.suggestions.chosen()
        if chosen is None or self.rec is None:
            self.status("No suggestion to accept.")
            return
        if self._save([*self.segments, chosen.segment]):
            self.suggestions.take()
            self.status(f"Accepted {chosen.name}.")
            self._show_suggestions()

    def reject(self) -> None:
        """Hotkey ``X``: drop the current suggestion."""
        chosen = self.suggestions.take()
        if chosen is None:
            self.status("No suggestion to reject.")
            return
        self.status(f"Rejected {chosen.name}.")
        self._show_suggestions()
        self._draw(self.playback.frame)

    # -- internals ---------------------------------------------------------------------------

    def _poll(self) -> None:
        """Show the search's segments once its job has ended."""
        if self.job_id is None or self.rec is None:
            return
        job = extractions.get(self.ctx, self.job_id)
        if not job.final:
            return
        self.job_id = None
        if job.status != "done" or job.result is None:
            self.found_info.content = f"*Search {job.status}: {job.error}*"
            return
        self.suggestions.set(job.result["segments"], self.segments)
        self._set_actions()
        self._refresh()
        self._show_suggestions()

    def _show_suggestions(self) -> None:
        pending = self.suggestions.pending
        names = tuple(s.name for s in pending) or (NONE,)
        if tuple(self.suggestion.options) != names:
            self.suggestion.options = names
        chosen = self.suggestions.chosen()
        if chosen is not None:
            self.suggestion.value = chosen.name
            self.found_info.content = (
                f"{len(pending)} suggested: `A` accepts, `X` rejects **{chosen.name}** "
                f"(PSM {chosen.psm_log_likelihood:.1f}, PHMM {chosen.phmm_log_likelihood:.0f} "
                f"nats, object at {', '.join(f'{v:.3f}' for v in chosen.theta)} m)")
        else:
            self.found_info.content = "*No suggestion left.*" if self.rec else ""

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
                + [s.segment.action for s in self.suggestions.pending])
        self.actions = action_list(self.rec.task if self.rec else None, used)
        if tuple(self.action.options) != tuple(self.actions) and self.actions:
            self.action.options = self.actions
        keys = [f"`{k}` {a}" for k, a in zip(_HOTKEYS, self.actions, strict=False)]
        self.keys.content = ("Hotkeys: " + " · ".join(keys) + " — add from the cursor; "
                             "`space` play/pause, `←` `→` step.")
        for k, command in enumerate(self._commands):
            command.label = (f"Label '{self.actions[k]}' at the cursor"
                             if k < len(self.actions) else f"Label action {k + 1}")

    def _save(self, segments: list[Segment]) -> bool:
        assert self.rec is not None
        try:
            self.segments = labels.set_labels(self.ctx, self.rec.id, segments)
        except ApprenticeError as exc:
            self.status(f"Not saved: {exc}")
            return False
        self._set_actions()
        self._refresh()
        return True

    def _refresh(self) -> None:
        names = tuple(_name(s) for s in self.segments) or (NONE,)
        if tuple(self.chosen.options) != names:
            self.chosen.options = names
        self.listing.content = "\n".join(
            f"- **{s.action}** [{s.start}, {s.end}) · {(s.end - s.start) / self.rec.fps:.2f} s"
            for s in self.segments) if self.segments and self.rec else "*No segments yet.*"
        self._chosen_changed()
        self._draw_axes()
        self._draw(self.playback.frame)

    def _draw_axes(self) -> None:
        cur, scales = cursor_series()
        self.timeline.series = (uplot.Series(label="t [s]"), *(
            uplot.Series(label=a, stroke=COLORS[i % len(COLORS)], width=10, spanGaps=False,
                         points=uplot.Series_Points(show=False))
            for i, a in enumerate(self.actions)), *(
            uplot.Series(label=f"suggested {a}", stroke=COLORS[i % len(COLORS)], width=5,
                         dash=(6.0, 4.0), alpha=0.7, spanGaps=False,
                         points=uplot.Series_Points(show=False))
            for i, a in enumerate(self.actions)), cur)
        n = max(1, len(self.actions))
        self.timeline.scales = {**scales,
                                "y": uplot.Scale(auto=False, range=(-0.7, n - 0.6 + ROW_OFFSET))}
        names = uplot.Axis(size=Y_AXES[1]["size"], splits=tuple(float(i) for i in range(n)),
                           values=tuple(self.actions) or ("",), font="11px sans-serif")
        self.timeline.axes = (Y_AXES[0], names)

    def _draw(self, k: int) -> None:
        rec = self.rec
        if rec is None or self.playback.rec is not rec:
            return
        tf = np.arange(rec.frame_count) / rec.fps
        rows = timeline_rows(self.segments, self.actions, rec.frame_count)
        rows += self.suggestions.rows(self.actions, rec.frame_count)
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
