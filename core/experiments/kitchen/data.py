"""The kitchen recordings as the experiment reads them: per task, split, on the frame clock.

Events and labels are on the frame clock (30 Hz), the hand path at 100 Hz; the path is resampled
to the frame times k / fps by linear interpolation, so every model and every window works on
frames. The object position is known per recording (the scene's object, as the vision sees it)
and is the PHMM's theta.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from core.errors import ExperimentError
from core.io import Recording, list_recordings, load_recording

__all__ = ["DEFAULT_RECORDINGS", "frame_positions", "recording_events", "object_position",
           "true_segments", "split_recordings", "load_task_recordings", "recordings_root",
           "kitchen_set_progress", "wait_for_kitchen_set"]

DEFAULT_RECORDINGS = Path(__file__).resolve().parents[3] / "recordings"
"""The embedded default data set (``apprentice generate kitchen`` builds it)."""


def frame_positions(rec: Recording) -> NDArray[np.float64]:
    """The hand path resampled to the frame times k / fps, (T_frames, D) [m].

    Raises:
        ExperimentError: if the recording has no trajectory or object position.
    """
    if rec.t is None or rec.position is None or rec.object_position is None:
        raise ExperimentError(f"recording {rec.id!r} lacks a trajectory or object position")
    times = np.arange(rec.frame_count) / rec.fps
    return np.stack([np.interp(times, rec.t, rec.position[:, d])
                     for d in range(rec.position.shape[1])], axis=1)


def recording_events(rec: Recording) -> NDArray[np.uint8]:
    """The recording's semantic events (T_frames,).

    Raises:
        ExperimentError: if it has none.
    """
    if rec.events is None:
        raise ExperimentError(f"recording {rec.id!r} has no semantic events")
    return rec.events


def object_position(rec: Recording) -> NDArray[np.float64]:
    """The recording's object position theta (D_theta,) [m].

    Raises:
        ExperimentError: if it has none.
    """
    if rec.object_position is None:
        raise ExperimentError(f"recording {rec.id!r} has no object position")
    return rec.object_position


def true_segments(rec: Recording) -> dict[str, tuple[int, int]]:
    """The labelled segments, action -> (start, end) [frames], half-open."""
    return {s.action: (int(s.start), int(s.end)) for s in rec.labels}


def split_recordings(
    recs: list[Recording], train_fraction: float, rng: np.random.Generator
) -> tuple[list[Recording], list[Recording]]:
    """A random split, ordered by id within each part: round(fraction n) train, >= 1 of each.

    Raises:
        ExperimentError: with fewer than two recordings.
    """
    if len(recs) < 2:
        raise ExperimentError(f"need >= 2 recordings of a task to split, got {len(recs)}")
    n_train = min(len(recs) - 1, max(1, int(round(train_fraction * len(recs)))))
    order = rng.permutation(len(recs))
    train = sorted((recs[i] for i in order[:n_train]), key=lambda r: r.id)
    test = sorted((recs[i] for i in order[n_train:]), key=lambda r: r.id)
    return train, test


def load_task_recordings(root: Path, task: str) -> list[Recording]:
    """Every recording of ``task`` under ``root``, in listing order (not validated again)."""
    recs = [load_recording(p, validate=False) for p in list_recordings(root)]
    return [r for r in recs if r.task == task]


def recordings_root(recordings_dir: str, wait_s: float = 0.0,
                    on_progress: Callable[[int, dict[str, float]], None] | None = None) -> Path:
    """The folder to read: ``recordings_dir``, or the embedded set (generated if missing).

    Args:
        recordings_dir: the folder ("" for the embedded set).
        wait_s: how long to wait for ``recordings_dir`` to hold the whole kitchen set (one
            that a builder is still writing), see :func:`wait_for_kitchen_set`; 0: read it
            as it is.
        on_progress: receives the waiting's progress.

    Raises:
        ExperimentError: ``recordings_dir`` holds no recordings, or is not complete in time.
    """
    if recordings_dir:
        root = Path(recordings_dir)
        if wait_s > 0:
            wait_for_kitchen_set(root, wait_s, on_progress)
        if not list_recordings(root):
            raise ExperimentError(f"no recordings under {root}; run `apprentice generate kitchen`")
        return root
    from core.sim.kitchen_dataset import generate_kitchen

    generate_kitchen(DEFAULT_RECORDINGS, seed=0)
    return DEFAULT_RECORDINGS


def kitchen_set_progress(root: Path) -> tuple[int, int, bool]:
    """(done, total, complete) of the whole kitchen set under ``root``.

    ``done`` counts the set's recordings whose ``recording.json`` is written (a recording's
    files are moved into place before it); ``complete`` is the generator's own word: its
    ``kitchen-index.json`` is of the current version, not the quick subset, and names every
    recording of the set.
    """
    from core.sim.kitchen_dataset import GENERATOR_VERSION, KITCHEN_COUNTS, recording_id

    ids = [recording_id(t, i) for t, n in KITCHEN_COUNTS.items() for i in range(n)]
    done = sum((root / rid / "recording.json").is_file() for rid in ids)
    try:
        index = json.loads((root / "kitchen-index.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return done, len(ids), False
    complete = (isinstance(index, dict) and index.get("generator") == GENERATOR_VERSION
                and index.get("quick") is False and sorted(index.get("recordings", [])) ==
                sorted(ids) and done == len(ids))
    return done, len(ids), complete


def wait_for_kitchen_set(root: Path, wait_s: float,
                         on_progress: Callable[[int, dict[str, float]], None] | None = None,
                         poll_s: float = 5.0) -> None:
    """Wait until ``root`` holds the whole kitchen set, reporting how far its build got.

    While it waits, ``on_progress(0, {"data_done", "data_total"})`` is called at the start
    and whenever the count of written recordings changes.

    Raises:
        ExperimentError: the set is not complete after ``wait_s`` seconds (the message
            names the folder and the count).
    """
    deadline = time.monotonic() + wait_s
    last = -1
    while True:
        done, total, complete = kitchen_set_progress(root)
        if complete:
            return
        if done != last and on_progress is not None:
            on_progress(0, {"data_done": float(done), "data_total": float(total)})
        last = done
        if time.monotonic() >= deadline:
            raise ExperimentError(
                f"the kitchen data set under {root} is not complete after {wait_s:g} s "
                f"({done} of {total} recordings); start the run again when it is built")
        time.sleep(min(poll_s, max(0.0, deadline - time.monotonic())) or poll_s)
