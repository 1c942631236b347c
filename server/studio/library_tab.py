"""The Library tab: the recordings (task, source, length, labelled), a task filter, upload.

Selecting a recording hands its id to ``on_select`` (the studio loads it into the playback).
Uploads go through the same staging and validation as ``POST /api/recordings``
(:func:`upload_bytes`), so a rejected file leaves nothing behind here too.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import PurePosixPath

import viser

from core.errors import ApprenticeError
from core.io import RecordingLimits
from server.config import Settings
from server.library import Library
from server.store import RecordingRow
from server.uploads import StagedFile, Staging, assemble_recording

__all__ = ["LibraryTab", "upload_bytes", "listing_markdown"]

ALL = "all tasks"
NONE = "(no recordings)"
_TABLE_ROWS = 40


def listing_markdown(rows: list[RecordingRow], labelled: set[str], total: int) -> str:
    """A markdown table of recordings: id, task, source, length, labelled."""
    if not rows:
        return "*No recordings yet: upload one, or run `apprentice generate kitchen`.*"
    lines = ["| recording | task | source | length | labels |", "|---|---|---|---|---|"]
    for r in rows[:_TABLE_ROWS]:
        seconds = float(r.meta.get("duration_s", (r.frames - 1) / r.fps))
        mark = "yes" if r.id in labelled else "-"
        lines.append(f"| {r.id} | {r.task} | {r.source} | {seconds:.1f} s | {mark} |")
    if total > _TABLE_ROWS:
        lines.append(f"\n*... and {total - _TABLE_ROWS} more (filter by task).*")
    return "\n".join(lines)


def upload_bytes(library: Library, settings: Settings, name: str, content: bytes) -> RecordingRow:
    """Store an uploaded file (a .zip of a recording folder, or one loose file) as REST does.

    Raises:
        InvalidData: the file is not a valid recording (nothing is kept).
        UploadTooLarge: over ``settings.max_upload_bytes``.
    """
    limits = RecordingLimits(max_frames=settings.max_frames)
    with Staging(settings.data_dir / "staging", settings.max_upload_bytes) as staging:
        path = staging.new_path(name)
        staging.charge(len(content))
        path.write_bytes(content)
        if PurePosixPath(name).suffix.lower() == ".zip":
            staged = staging.unzip(path)
        else:
            staged = [StagedFile(PurePosixPath(path).name, path)]
        rec, folder = assemble_recording(staged, task=None, fps=None,
                                         target_root=library.uploads, limits=limits)
    try:
        return library.add(rec, folder)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise


class LibraryTab:
    """The recordings list of the studio.

    Args:
        server: the viser server (controls go into the active GUI container).
        library: the server's recordings.
        settings: upload limits and staging folder.
        on_select: called with a recording id when the selection changes.
        status: shows a one-line message.
    """

    def __init__(self, server: viser.ViserServer, library: Library, settings: Settings,
                 on_select: Callable[[str], None], status: Callable[[str], None]) -> None:
        self.library, self.settings = library, settings
        self.on_select, self.status = on_select, status
        gui = server.gui
        self.task = gui.add_dropdown("Task", (ALL,), initial_value=ALL)
        self.recording = gui.add_dropdown("Recording", (NONE,), initial_value=NONE)
        self._playback_folder = gui.add_folder("Playback", expand_by_default=True)
        with gui.add_folder("All recordings", expand_by_default=False):
            self.table = gui.add_markdown("")
        self.upload = gui.add_upload_button("Upload a recording", icon=viser.Icon.UPLOAD,
                                            hint=".zip of a recording folder (small files; "
                                                 "big ones go over REST)")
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
        """Re-read the listing (only redraws when recordings or labels changed)."""
        store = self.library.store
        tasks = sorted({r.task for r in store.list_recordings(limit=1_000_000)[0]})
        task = None if self.task.value == ALL else self.task.value
        rows, total = store.list_recordings(task=task, limit=500)
        labelled = store.labelled_ids()
        ids = {r.id for r in rows}
        seen = (tuple(tasks), tuple(r.id for r in rows), tuple(sorted(labelled & ids)))
        if seen == self._seen and not force:
            return
        self._seen = seen
        if tuple(self.task.options) != (ALL, *tasks):
            self.task.options = (ALL, *tasks)
        self.table.content = listing_markdown(rows, labelled, total)
        ids = tuple(r.id for r in rows) or (NONE,)
        if tuple(self.recording.options) != ids:
            self.recording.options = ids

    def select(self, recording_id: str) -> None:
        """Select a recording (switching the task filter off if it hides it)."""
        if recording_id not in self.recording.options:
            self.task.value = ALL
            self.refresh(force=True)
        self.recording.value = recording_id

    def _selected(self) -> None:
        if self.recording.value != NONE:
            self.on_select(self.recording.value)

    def _uploaded(self) -> None:
        file = self.upload.value
        self.status(f"Checking upload {file.name} ({len(file.content) / 1e6:.1f} MB) ...")
        try:
            row = upload_bytes(self.library, self.settings, file.name, file.content)
        except ApprenticeError as exc:
            self.status(f"Upload rejected: {exc}")
            return
        self.refresh(force=True)
        self.select(row.id)
        self.status(f"Uploaded {row.id} ({row.task}, {row.frames} frames).")
