"""The Library tab: the recordings (task, source, length, labelled), a task filter, upload.

While the embedded demonstration data is being built (:func:`server.services.data.
build_progress`), a line at the top says how far it got (done/total recordings, time left),
and an empty library says that its recordings are on their way.

Selecting a recording hands its id to ``on_select`` (the studio loads it into the playback).
Uploads go through the service ``POST /api/recordings`` calls
(:func:`server.services.recordings.ingest`), so a rejected file leaves nothing behind here too.
"""

from __future__ import annotations

import io
from collections.abc import Callable
from typing import Any

import viser

from core.errors import ApprenticeError
from core.motion.joint_maps import JOINT_MAPS
from core.motion.skeleton import LENGTH_UNITS, UP_AXES
from server.services import Context, RecordingRow, data, recordings

__all__ = ["LibraryTab", "listing_markdown"]

ALL = "all tasks"
NONE = "(no recordings)"
BUILDING = "(the demonstration data is being built)"
_TABLE_ROWS = 40


def listing_markdown(rows: list[RecordingRow], labelled: set[str], total: int,
                     building: str = "") -> str:
    """A markdown table of recordings: id, task, source, length, labelled.

    Args:
        rows: the recordings shown.
        labelled: ids of those with labels.
        total: how many the filter matches.
        building: the data build's progress line while it runs ("" when it does not).
    """
    if not rows:
        if building:
            return f"*No recordings yet: they arrive as they are built.* {building}"
        return "*No recordings yet: upload one, or run `apprentice generate kitchen`.*"
    lines = ["| recording | task | source | length | labels |", "|---|---|---|---|---|"]
    for r in rows[:_TABLE_ROWS]:
        seconds = float(r.meta.get("duration_s", (r.frames - 1) / r.fps))
        mark = "yes" if r.id in labelled else "-"
        lines.append(f"| {r.id} | {r.task} | {r.source} | {seconds:.1f} s | {mark} |")
    if total > _TABLE_ROWS:
        lines.append(f"\n*... and {total - _TABLE_ROWS} more (filter by task).*")
    return "\n".join(lines)


class LibraryTab:
    """The recordings list of the studio.

    Args:
        server: the viser server (controls go into the active GUI container).
        ctx: the server's services.
        on_select: called with a recording id when the selection changes.
        status: shows a one-line message.
    """

    def __init__(self, server: viser.ViserServer, ctx: Context,
                 on_select: Callable[[str], None], status: Callable[[str], None]) -> None:
        self.ctx = ctx
        self.on_select, self.status = on_select, status
        gui = server.gui
        self.data_line = gui.add_markdown("", visible=False)
        self.task = gui.add_dropdown("Task", (ALL,), initial_value=ALL)
        self.recording = gui.add_dropdown("Recording", (NONE,), initial_value=NONE)
        self._playback_folder = gui.add_folder("Playback", expand_by_default=True)
        with gui.add_folder("All recordings", expand_by_default=False):
            self.table = gui.add_markdown("")
        self.upload = gui.add_upload_button(
            "Upload a recording", icon=viser.Icon.UPLOAD,
            hint=".zip of a recording folder, or a motion file (.bvh, DeepMimic .txt/.json, "
                 "joint positions .csv/.npy); big files go over REST")
        with gui.add_folder("Upload options", expand_by_default=False):
            self.task_input = gui.add_text("Task", "", hint="the task of loose files "
                                                            "(a recording folder names its own)")
            self.fps_input = gui.add_number("Frame rate [1/s]", 0.0, min=0.0, max=1000.0,
                                            step=1.0, hint="0: the file's own rate (30 for "
                                                           "loose files without one)")
            self.unit_input = gui.add_dropdown("Length unit", ("(file's)", *LENGTH_UNITS),
                                               hint="BVH needs it; CSV/NPY default to metres")
            self.up_input = gui.add_dropdown("Up axis", ("(file's)", *UP_AXES))
            self.map_input = gui.add_dropdown("Joint map", ("(none)", *sorted(JOINT_MAPS)),
                                              hint="names of a CSV/NPY of joint positions")
        self._seen: tuple = ()
        self.task.on_update(lambda _: self.refresh(force=True))
        self.recording.on_update(lambda _: self._selected())
        self.upload.on_upload(lambda _: self._uploaded())
        self.refresh(force=True)

    @property
    def playback_folder(self) -> viser.GuiFolderHandle:
        """Where the studio puts the playback controls."""
        return self._playback_folder

    def refresh(self, force: bool = False) -> None:
        """Re-read the listing (only redraws when recordings, labels or the build changed)."""
        tasks = recordings.tasks(self.ctx)
        task = None if self.task.value == ALL else self.task.value
        found = recordings.page(self.ctx, task=task, limit=500)
        rows, total, labelled = found.rows, found.total, found.labelled
        built = data.build_progress(self.ctx)
        building = built.text if built.status in ("idle", "building", "failed") else ""
        seen = (tuple(tasks), tuple(r.id for r in rows), tuple(sorted(labelled)), building)
        if seen == self._seen and not force:
            return
        self._seen = seen
        self.data_line.content = f"**Data:** {building}" if building else ""
        self.data_line.visible = bool(building)
        if tuple(self.task.options) != (ALL, *tasks):
            self.task.options = (ALL, *tasks)
        self.table.content = listing_markdown(rows, labelled, total, building)
        ids = tuple(r.id for r in rows) or ((BUILDING,) if building and
                                            built.status != "failed" else (NONE,))
        if tuple(self.recording.options) != ids:
            self.recording.options = ids

    def select(self, recording_id: str) -> None:
        """Select a recording (switching the task filter off if it hides it)."""
        if recording_id not in self.recording.options:
            self.task.value = ALL
            self.refresh(force=True)
        self.recording.value = recording_id

    def _selected(self) -> None:
        if self.recording.value not in (NONE, BUILDING):
            self.on_select(self.recording.value)

    def _uploaded(self) -> None:
        file = self.upload.value
        self.upload_file(file.name, file.content)

    def upload_options(self) -> dict[str, Any]:
        """The upload options set in the tab (those left at their default are not passed)."""
        out: dict[str, Any] = {}
        if str(self.task_input.value).strip():
            out["task"] = str(self.task_input.value).strip()
        if float(self.fps_input.value) > 0:
            out["fps"] = float(self.fps_input.value)
        if self.unit_input.value in LENGTH_UNITS:
            out["unit"] = self.unit_input.value
        if self.up_input.value in UP_AXES:
            out["up_axis"] = self.up_input.value
        if self.map_input.value in JOINT_MAPS:
            out["joint_map"] = self.map_input.value
        return out

    def upload_file(self, name: str, content: bytes) -> RecordingRow | None:
        """Store an uploaded file as ``POST /api/recordings`` does, select it, say what happened.

        Returns:
            The new recording's row, or None when the upload was rejected (nothing is kept).
        """
        self.status(f"Checking upload {name} ({len(content) / 1e6:.1f} MB) ...")
        try:
            row = recordings.ingest(self.ctx, [recordings.Incoming(name, io.BytesIO(content))],
                                    **self.upload_options())
        except ApprenticeError as exc:
            self.status(f"Upload rejected: {exc}")
            return None
        self.refresh(force=True)
        self.select(row.id)
        self.status(f"Uploaded {row.id} ({row.task}, {row.frames} frames).")
        return row
