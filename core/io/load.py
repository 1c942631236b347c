"""Loading recordings: a folder into a :class:`Recording`, and the folders under a root.

The arrays of ``trajectory.npz``, ``events.npz``, ``gt_contacts.npz`` and ``skeleton.npz``
(a :class:`core.motion.SkeletonStream`) are read eagerly; the
video and depth frames stay on disk until asked for (:mod:`core.io.video`). A recording is
built from what validation read (:func:`recording_from`), so loading a validated folder reads
each file once.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from core.errors import NotFound
from core.io.format import META_FILE, Recording, RecordingLimits
from core.io.labels import Segment
from core.io.npz import read_format_npz
from core.io.scene_track import SceneTrack
from core.io.validate import EAGER_FILES, RecordingContents, check_recording, parse_camera
from core.motion.skeleton import SkeletonStream

__all__ = ["load_recording", "recording_from", "list_recordings"]


def load_recording(path: str | os.PathLike[str], *, validate: bool = True) -> Recording:
    """Load a recording folder; arrays are read eagerly, video and depth lazily.

    Args:
        path: the recording folder.
        validate: run :func:`core.io.validate.check_recording` first (any task name that
            follows the name rule is accepted); recommended for anything uploaded.

    Raises:
        NotFound: if the folder or its recording.json does not exist.
        RecordingFormatError: if validation fails.
    """
    folder = Path(path)
    if not (folder / META_FILE).is_file():
        raise NotFound(f"no recording at {folder} (no {META_FILE})")
    if validate:
        return recording_from(check_recording(folder, tasks=None), folder)
    meta = json.loads((folder / META_FILE).read_text(encoding="utf-8"))
    arrays = {name: read_format_npz(name, folder / name, RecordingLimits())
              for name in EAGER_FILES if name in meta["files"]}
    labels = tuple(Segment(**s) for s in meta["labels"])
    return recording_from(RecordingContents(meta, labels, parse_camera(meta), arrays), folder)


def recording_from(contents: RecordingContents, folder: Path) -> Recording:
    """The :class:`Recording` of a folder whose files ``contents`` holds (nothing is read).

    Args:
        contents: ``recording.json`` and the eager arrays, as validation read them (or as a
            writer checked them before writing them to ``folder``).
        folder: where the recording's files are.
    """
    meta = contents.meta
    arrays = {f"{name}:{k}": v for name, data in contents.arrays.items() for k, v in data.items()}
    return Recording(
        id=meta["id"],
        task=meta["task"],
        source=meta["source"],
        fps=float(meta["fps"]),
        frame_count=int(meta["frame_count"]),
        labels=contents.labels,
        label_source=meta["label_source"],
        t=_f64(arrays.get("trajectory.npz:t")),
        position=_f64(arrays.get("trajectory.npz:position")),
        object_position=_f64(arrays.get("trajectory.npz:object_position")),
        events=_as(arrays.get("events.npz:events"), np.uint8),
        relations=_as(arrays.get("events.npz:relations"), np.int8),
        pairs=_as(arrays.get("events.npz:pairs"), np.int32),
        gt_contacts=_as(arrays.get("gt_contacts.npz:contacts"), np.uint8),
        gt_pairs=arrays.get("gt_contacts.npz:pairs"),
        skeleton=_skeleton(contents.arrays.get("skeleton.npz")),
        scene=(SceneTrack.from_arrays(contents.arrays["scene.npz"])
               if "scene.npz" in contents.arrays else None),
        camera=contents.camera,
        path=Path(folder),
        files=tuple(meta["files"]),
        extra=meta.get("extra", {}),
    )


def _skeleton(arrays: Mapping[str, np.ndarray] | None) -> SkeletonStream | None:
    """The stream of skeleton.npz's arrays (already checked), quaternions renormalised."""
    if arrays is None:
        return None
    q = arrays.get("orientations")
    if q is not None:
        q = np.asarray(q, dtype=np.float64)
        q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    return SkeletonStream(np.asarray(arrays["t"], dtype=np.float64),
                          np.asarray(arrays["positions"], dtype=np.float64),
                          tuple(str(j) for j in arrays["joints"]), q)


def _f64(a: np.ndarray | None) -> NDArray[np.float64] | None:
    return None if a is None else np.asarray(a, dtype=np.float64)


def _as(a: np.ndarray | None, dtype: type) -> np.ndarray | None:
    return None if a is None else np.asarray(a, dtype=dtype)


def list_recordings(root: str | os.PathLike[str]) -> list[Path]:
    """Recording folders directly under ``root`` (those with a recording.json), sorted by name.

    Hidden folders (temporary writes in progress) are skipped; a missing root gives [].
    """
    root = Path(root)
    if not root.is_dir():
        return []
    return sorted(
        p for p in root.iterdir()
        if p.is_dir() and not p.name.startswith(".") and (p / META_FILE).is_file()
    )
