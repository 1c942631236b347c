"""Use a trained model on a recording: its likelihood and the best-scoring windows.

The windows are scored in memory bounded independently of the recording's length
(:func:`core.semantic.top_subsequences`); their number is bounded too: by default the longest
window is :data:`LENGTH_MARGIN` longer than the longest segment the PSM was trained on (its
summary's ``segment_lengths``; the whole recording for a model whose summary has none), and a
request whose windows outnumber ``max_windows`` is refused before any is scored.

A PSM scores with its own phase mapping: an arc-length PSM phases each window by the arc
length of the hand path over it (on the frame clock, :func:`core.models.frames.frame_positions`;
:func:`core.semantic.top_path_windows`) and refuses a recording without a trajectory. It bins
every sample of every window, so its budget is its own: window samples (sum of the window
lengths, :func:`core.semantic.path_window_cells`) against ``max_window_samples``, whose default
is about as many seconds of work as ``max_windows``' for uniform windows.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from core.errors import InvalidData, InvalidParameter
from core.io import Recording
from core.models.frames import frame_positions
from core.semantic import (
    PSM,
    SubsequenceScores,
    log_likelihood,
    path_window_cells,
    top_path_windows,
    top_subsequences,
    window_count,
)

__all__ = ["recognize", "LENGTH_MARGIN", "MAX_WINDOWS", "MAX_WINDOW_SAMPLES"]

LENGTH_MARGIN = 0.25
"""Default longest window: the longest training segment times 1 + this."""
MAX_WINDOWS = 20_000_000
"""Default budget of windows one call scores (a few seconds of work)."""
MAX_WINDOW_SAMPLES = 200_000_000
"""Default budget of window samples an arc-length PSM bins in one call (about 35 million a
second on one core: a few seconds of work, as :data:`MAX_WINDOWS` for uniform windows)."""


def recognize(kind: str, body: Mapping[str, Any], rec: Recording, *, top: int = 5,
              min_length: int | None = None, max_length: int | None = None,
              max_windows: int = MAX_WINDOWS,
              max_window_samples: int = MAX_WINDOW_SAMPLES) -> dict[str, Any]:
    """Score a recording with a model and, for a PSM, find the best windows (Eq. (10)).

    Args:
        kind: the model's kind.
        body: the model's JSON body.
        rec: the recording to score.
        top: how many windows to return.
        min_length: shortest window [frames] (default: the PSM's number of states, >= 2).
        max_length: longest window [frames] (default: the longest training segment plus
            :data:`LENGTH_MARGIN`, at most the whole recording).
        max_windows: most windows to score (uniform phase).
        max_window_samples: most window samples to bin (arc-length phase).

    Returns:
        ``{"log_likelihood": L* of the whole recording, "segments": [{start, end,
        log_likelihood}, ...]}``, best first.

    Raises:
        InvalidParameter: the kind cannot recognise, bad window lengths, or more windows than
            ``max_windows`` (window samples than ``max_window_samples``).
        InvalidData: the recording lacks the events the model reads, or the trajectory an
            arc-length PSM reads.
    """
    if kind != "psm":
        raise InvalidParameter(f"recognition is implemented for psm models, not {kind!r}")
    psm = PSM.from_dict(body["psm"])
    if rec.events is None:
        raise InvalidData(f"recording {rec.id!r} has no events to recognise")
    n = len(rec.events)
    lo = min_length or max(2, psm.n_states)
    hi = min(max_length or max(lo, _default_max_length(body, n)), n)
    if not lo <= hi:
        raise InvalidParameter(f"min_length={lo} must be <= max_length={hi}")
    if psm.phase == "arc_length":
        if rec.position is None or rec.t is None:
            raise InvalidData(f"recording {rec.id!r} has no trajectory: this PSM's phase is the "
                              "arc length of the hand's path, it cannot score without one")
        count, what, most = path_window_cells(n, lo, hi), "window samples", max_window_samples
    else:
        count, what, most = window_count(n, lo, hi), "windows", max_windows
    if count > most:
        raise InvalidParameter(
            f"windows of {lo} to {hi} frames in {n} frames are {count} {what}; at most "
            f"{most} are scored at once: give a smaller max_length")
    whole, windows = _score(psm, rec, lo, hi, top)
    return {
        "log_likelihood": whole,
        "phase": psm.phase,
        "segments": [{"start": s, "end": e, "log_likelihood": v}
                     for s, e, v in windows.as_tuples()],
    }


def _score(psm: PSM, rec: Recording, lo: int, hi: int, top: int
           ) -> tuple[float, SubsequenceScores]:
    """L* of the whole recording and its ``top`` best windows, with the PSM's own phase."""
    assert rec.events is not None  # recognize checked
    if psm.phase == "uniform":
        return log_likelihood(psm, rec.events), top_subsequences(psm, rec.events, lo, hi, top)
    x = frame_positions(rec)
    return (log_likelihood(psm, rec.events, path=x),
            top_path_windows(psm, rec.events, x, lo, hi, top))


def _default_max_length(body: Mapping[str, Any], n: int) -> int:
    lengths = body.get("summary", {}).get("segment_lengths")
    if not lengths:
        return n
    return math.ceil(max(lengths) * (1.0 + LENGTH_MARGIN))
