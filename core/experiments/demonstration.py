"""A learning run's demonstration: a segment of a recording a person uploaded or recorded.

Every experiment that imitates a motion (humanoid, liquid, via-point) takes a
:class:`Demonstration` in its config, ``demonstration: {recording, start, end}``, frames on the
recording's frame clock, half-open. The server turns the recording's id into its folder
(``path``) before the run is queued; from the CLI, ``path`` may be given directly
(``--set demonstration.path=recordings/milk-00``). An empty demonstration (no recording and
no path) means the experiment's built-in example.

Each such experiment module also offers ``check_demonstration(config, recording)`` (named by
its :class:`~core.experiments.registry.ExperimentSpec`): a quick check that the segment holds
the data the experiment needs, run before the run is queued so that a bad demonstration is a
422 naming the problem rather than a failed run.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from core.config import check_config, param
from core.errors import InvalidParameter
from core.io import Recording, Segment, load_recording

__all__ = ["Demonstration", "open_demonstration", "ID_OR_EMPTY"]

ID_OR_EMPTY = r"(|[A-Za-z0-9][A-Za-z0-9_.\-]{0,127})"
"""A recording id (core.io.ID_PATTERN) or nothing."""


@dataclass(frozen=True)
class Demonstration:
    """Which recording, and which frames of it, a run imitates.

    Attributes:
        recording: the recording's id ("" for the experiment's built-in demonstration).
        start: first frame of the segment (frame clock).
        end: one past the segment's last frame; 0 means the recording's end.
        path: the recording's folder; the server fills it in from ``recording``.
    """

    recording: str = param("", pattern=ID_OR_EMPTY, max_length=128)
    start: int = param(0, ge=0, le=10_000_000)
    end: int = param(0, ge=0, le=10_000_000)
    path: str = param("", max_length=4096, pattern=r"[^\x00]*")

    def __post_init__(self) -> None:
        check_config(self)
        if self.end and self.end <= self.start:
            raise InvalidParameter(f"demonstration.end={self.end} must be 0 (to the end) or > "
                                   f"demonstration.start={self.start}")

    @property
    def given(self) -> bool:
        """Whether a recording is named (else the built-in demonstration is used)."""
        return bool(self.recording or self.path)


def open_demonstration(demo: Demonstration) -> tuple[Recording, Segment]:
    """Load the demonstration's recording and its segment (labelled with the recording's task).

    Raises:
        InvalidParameter: no path to load from, or a segment outside the recording.
        RecordingFormatError: the folder is not a valid recording.
    """
    if not demo.path:
        raise InvalidParameter(f"demonstration {demo.recording!r} has no path: the server "
                               "fills it in from the recording's id (CLI: set "
                               "demonstration.path)")
    rec = load_recording(Path(demo.path))
    end = demo.end or rec.frame_count
    if not 0 <= demo.start < end <= rec.frame_count:
        raise InvalidParameter(f"demonstration [{demo.start}, {end}) must lie inside the "
                               f"recording's {rec.frame_count} frames")
    return rec, Segment(rec.task, demo.start, end)
