"""Use cases of labels: read and replace a recording's action segments, list the actions."""

from __future__ import annotations

from collections.abc import Sequence

from core.io import Segment, check_segments
from server.services.context import Context

__all__ = ["get_labels", "set_labels", "actions", "labelled_ids"]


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


def actions(ctx: Context) -> list[str]:
    """The action names used in any label, sorted."""
    return ctx.store.actions()


def labelled_ids(ctx: Context) -> set[str]:
    """Ids of the recordings that have labels."""
    return ctx.store.labelled_ids()
