"""The recordings the server knows: the embedded data set and uploads, indexed in the store.

Arrays stay in the recording folders (``core.io``); the store holds one row per
recording and its labels. Ground-truth labels of a recording seed its labels when it is first
indexed; after that the store's labels are the user's, edited over REST or in the studio.
"""

from __future__ import annotations

import shutil
import threading
from collections import OrderedDict
from pathlib import Path

from core.io import Recording, list_recordings, load_recording
from core.io.labels import check_segments
from server.store import RecordingRow, Store

__all__ = ["Library", "row_of"]

_CACHE_SIZE = 16


def row_of(rec: Recording, path: Path) -> RecordingRow:
    """The index row of a loaded recording."""
    duration = (rec.frame_count - 1) / rec.fps if rec.frame_count > 1 else 0.0
    meta = {"files": list(rec.files), "duration_s": duration,
            "label_source": rec.label_source, "has_video": rec.has_video,
            "has_trajectory": rec.position is not None, "has_events": rec.events is not None}
    return RecordingRow(rec.id, rec.task, rec.source, float(rec.fps), int(rec.frame_count),
                        str(path), meta=meta)


class Library:
    """Recordings by id, with a small cache of loaded ones.

    Args:
        store: the SQLite store.
        embedded: folder of the embedded (generated) data set.
        uploads: folder where uploaded recordings are kept.
    """

    def __init__(self, store: Store, embedded: Path, uploads: Path) -> None:
        self.store = store
        self.embedded = Path(embedded)
        self.uploads = Path(uploads)
        self._cache: OrderedDict[str, Recording] = OrderedDict()
        self._lock = threading.Lock()

    def clean_partial_writes(self) -> list[Path]:
        """Remove what a crash mid-write left: hidden temporary folders of the two roots.

        Returns:
            The paths removed.
        """
        removed = []
        for root in (self.embedded, self.uploads):
            if root.is_dir():
                for p in root.iterdir():
                    if p.name.startswith((".tmp-", ".old-")) and p.is_dir():
                        shutil.rmtree(p, ignore_errors=True)
                        removed.append(p)
        return removed

    def sync(self) -> list[str]:
        """Index recordings on disk that the store lacks; forget rows whose folder is gone.

        Returns:
            The ids newly indexed.
        """
        rows, _ = self.store.list_recordings(limit=1_000_000)
        known = {r.id: r for r in rows}
        for row in known.values():
            if not (Path(row.path) / "recording.json").is_file():
                self.store.delete_recording(row.id)
        added = []
        for folder in [*list_recordings(self.embedded), *list_recordings(self.uploads)]:
            if folder.name in known and (folder / "recording.json").is_file():
                continue
            rec = load_recording(folder, validate=False)
            self.add(rec, folder)
            added.append(rec.id)
        return added

    def add(self, rec: Recording, folder: Path) -> RecordingRow:
        """Index a recording that is in place on disk, seeding its labels."""
        labels = check_segments(rec.labels, rec.frame_count)
        return self.store.add_recording(row_of(rec, folder), labels)

    def get(self, recording_id: str) -> Recording:
        """Load a recording by id (cached).

        Raises:
            NotFound: no such recording.
        """
        row = self.store.get_recording(recording_id)
        with self._lock:
            rec = self._cache.get(recording_id)
            if rec is not None:
                self._cache.move_to_end(recording_id)
                return rec
        rec = load_recording(Path(row.path), validate=False)
        with self._lock:
            self._cache[recording_id] = rec
            while len(self._cache) > _CACHE_SIZE:
                self._cache.popitem(last=False)
        return rec

    def delete(self, recording_id: str) -> None:
        """Delete a recording's row, labels and folder.

        Raises:
            NotFound: no such recording.
        """
        row = self.store.get_recording(recording_id)
        self.store.delete_recording(recording_id)
        with self._lock:
            self._cache.pop(recording_id, None)
        shutil.rmtree(row.path, ignore_errors=True)
