"""The kitchen recordings as the experiment reads them: per task, split, on the frame clock.

Events and labels are on the frame clock (30 Hz), the hand path at 100 Hz; the path is resampled
to the frame times k / fps by linear interpolation, so every model and every window works on
frames. The object position is known per recording (the scene's object, as the vision sees it)
and is the PHMM's theta.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from core.errors import ExperimentError
from core.io import Recording, list_recordings, load_recording

__all__ = ["DEFAULT_RECORDINGS", "frame_positions", "recording_events", "object_position",
           "true_segments", "split_recordings", "load_task_recordings", "recordings_root"]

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


def recordings_root(recordings_dir: str) -> Path:
    """The folder to read: ``recordings_dir``, or the embedded set (generated if missing).

    Raises:
        ExperimentError: ``recordings_dir`` holds no recordings.
    """
    if recordings_dir:
        root = Path(recordings_dir)
        if not list_recordings(root):
            raise ExperimentError(f"no recordings under {root}; run `apprentice generate kitchen`")
        return root
    from core.sim.kitchen_dataset import generate_kitchen

    generate_kitchen(DEFAULT_RECORDINGS, seed=0)
    return DEFAULT_RECORDINGS
