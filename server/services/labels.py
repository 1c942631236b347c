"""Use cases of labels: read, replace, export and import a recording's action segments.

Also the action names in use and the segments too short to train a model on.
"""

from __future__ import annotations

from collections.abc import Sequence

from core.io import Segment, check_segments
from core.io.label_files import read_labels, write_labels
from core.models.training import MIN_PATH_SAMPLES
from core.semantic.events import min_sequence_length
from core.semantic.psm import DEFAULT_STATES
from server.services.context import Context

__all__ = ["get_labels", "set_labels", "actions", "labelled_ids", "export_labels",
           "import_labels", "MIN_MODEL_FRAMES", "too_short"]

MIN_MODEL_FRAMES = max(min_sequence_length(DEFAULT_STATES["uniform"]), MIN_PATH_SAMPLES)
"""The fewest frames a segment needs to train a PSM (its default states, never below the
uniform default, :data:`core.semantic.psm.STATES_RULE`) and a PHMM."""


def get_labels(ctx: Context, recording_id: str) -> list[Segment]:
    """The action segments of a recording, by start frame.

    Raises:
        NotFound: no such recording.
    """
    return ctx.store.get_labels(recording_id)


def set_labels(ctx: Context, recording_id: str, segments: Sequence[Segment]) -> list[Segment]:
    """Replace a recording's action segments after checking them (:mod:`core.io.labels`).

    Raises:
        NotFound: no such recording.
        InvalidData: a bad action name, a segment outside the recording, or two segments of
            one action overlapping (nothing is changed then).
    """
    row = ctx.store.get_recording(recording_id)
    return ctx.store.set_labels(recording_id, check_segments(segments, row.frames))


def export_labels(ctx: Context, recording_id: str, fmt: str) -> str:
    """A recording's segments as the text of a ``json`` or ``csv`` file.

    The formats are those of :mod:`core.io.label_files`.

    Raises:
        NotFound: no such recording.
        InvalidParameter: an unknown format.
    """
    return write_labels(recording_id, get_labels(ctx, recording_id), fmt)


def import_labels(ctx: Context, recording_id: str, data: bytes, fmt: str) -> list[Segment]:
    """Replace a recording's segments by those of a ``json`` or ``csv`` file's bytes.

    Raises:
        NotFound: no such recording.
        InvalidParameter: an unknown format.
        InvalidData: a file too large or malformed, or segments that do not fit the recording
            (nothing is changed then).
    """
    ctx.store.get_recording(recording_id)  # NotFound before the file is read
    return set_labels(ctx, recording_id, read_labels(data, fmt))


def too_short(segments: Sequence[Segment]) -> list[Segment]:
    """The segments with fewer than :data:`MIN_MODEL_FRAMES` frames (no PSM or PHMM from them)."""
    return [s for s in segments if s.length < MIN_MODEL_FRAMES]


def actions(ctx: Context) -> list[str]:
    """The action names used in any label, sorted."""
    return ctx.store.actions()


def labelled_ids(ctx: Context) -> set[str]:
    """Ids of the recordings that have labels."""
    return ctx.store.labelled_ids()
