"""Whether a recording segment can be imitated: checked before a run is queued (a 422)."""

from __future__ import annotations

from core.errors import InvalidData, NotFound
from core.experiments.demonstration import Demonstration, open_demonstration
from core.experiments.humanoid.config import HumanoidConfig
from core.experiments.humanoid.demonstration import MIN_DURATION
from core.io import Recording, Segment, segment_skeleton
from core.motion import REQUIRED_JOINTS, SkeletonStream

__all__ = ["check_demonstration", "demonstration_stream"]


def _segment_stream(recording: Recording, start: int, end: int) -> SkeletonStream:
    """The segment's skeleton stream, times from 0, checked for what imitation needs.

    Raises:
        InvalidData: no skeleton, too few samples, a segment shorter than
            :data:`~core.experiments.humanoid.demonstration.MIN_DURATION`, a joint missing.
    """
    end = end or recording.frame_count
    try:
        stream = segment_skeleton(recording, Segment(recording.task, start, end))
    except NotFound as exc:
        raise InvalidData(f"{exc}: the humanoid imitates a person's motion; upload it as a "
                          "BVH, DeepMimic or joint-position (CSV/NPY) file") from exc
    missing = [j for j in REQUIRED_JOINTS if not stream.has(j)]
    if missing:
        raise InvalidData(f"recording {recording.id!r}: the skeleton has no joint "
                          f"{missing[0]!r} (whole-body imitation needs {list(REQUIRED_JOINTS)})")
    duration = float(stream.t[-1] - stream.t[0])
    if duration < MIN_DURATION:
        raise InvalidData(f"segment [{start}, {end}) of recording {recording.id!r} lasts "
                          f"{duration:.3f} s; the humanoid needs at least {MIN_DURATION} s")
    return SkeletonStream(stream.t - stream.t[0], stream.positions, stream.joints,
                          stream.orientations)


def check_demonstration(config: HumanoidConfig, recording: Recording) -> None:
    """Refuse a demonstration the humanoid cannot imitate (before the run is queued).

    Raises:
        InvalidData: naming what is missing: no skeleton in the recording, a joint it needs,
            a segment too short.
    """
    demo = config.demonstration
    _segment_stream(recording, demo.start, demo.end)


def demonstration_stream(demo: Demonstration) -> tuple[str, str, SkeletonStream]:
    """The demonstration's name, source and skeleton stream (times from 0).

    Raises:
        InvalidParameter: no path, or a segment outside the recording.
        InvalidData: as :func:`check_demonstration`.
    """
    recording, segment = open_demonstration(demo)
    stream = _segment_stream(recording, segment.start, segment.end)
    name = f"{recording.id}[{segment.start}:{segment.end}]"
    source = (f"recording {recording.id!r} ({recording.source}), frames [{segment.start}, "
              f"{segment.end}) at {recording.fps:g} fps")
    return name, source, stream
