"""Use a trained model on a recording: its likelihood and the best-scoring windows.

The windows are scored in memory bounded independently of the recording's length
(:func:`core.semantic.top_subsequences`); their number is bounded too: by default the longest
window is :data:`LENGTH_MARGIN` longer than the longest segment the PSM was trained on (its
summary's ``segment_lengths``; the whole recording for a model whose summary has none), and a
request whose windows outnumber ``max_windows`` is refused before any is scored.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from core.errors import InvalidData, InvalidParameter
from core.io import Recording
from core.semantic import PSM, log_likelihood, top_subsequences, window_count

__all__ = ["recognize", "LENGTH_MARGIN", "MAX_WINDOWS"]

LENGTH_MARGIN = 0.25
"""Default longest window: the longest training segment times 1 + this."""
MAX_WINDOWS = 20_000_000
"""Default budget of windows one call scores (a few seconds of work)."""


def recognize(kind: str, body: Mapping[str, Any], rec: Recording, *, top: int = 5,
              min_length: int | None = None, max_length: int | None = None,
              max_windows: int = MAX_WINDOWS) -> dict[str, Any]:
    """Score a recording with a model and, for a PSM, find the best windows (Eq. (10)).

    Args:
        kind: the model's kind.
        body: the model's JSON body.
        rec: the recording to score.
        top: how many windows to return.
        min_length: shortest window [frames] (default: the PSM's number of states, >= 2).
        max_length: longest window [frames] (default: the longest training segment plus
            :data:`LENGTH_MARGIN`, at most the whole recording).
        max_windows: most windows to score.

    Returns:
        ``{"log_likelihood": L* of the whole recording, "segments": [{start, end,
        log_likelihood}, ...]}``, best first.

    Raises:
        InvalidParameter: the kind cannot recognise, bad window lengths, or more windows than
            ``max_windows``.
        InvalidData: the recording lacks the events the model reads.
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
    count = window_count(n, lo, hi)
    if count > max_windows:
        raise InvalidParameter(
            f"windows of {lo} to {hi} frames in {n} frames are {count} windows; at most "
            f"{max_windows} are scored at once: give a smaller max_length")
    windows = top_subsequences(psm, rec.events, lo, hi, top)
    return {
        "log_likelihood": log_likelihood(psm, rec.events),
        "segments": [{"start": s, "end": e, "log_likelihood": v}
                     for s, e, v in windows.as_tuples()],
    }


def _default_max_length(body: Mapping[str, Any], n: int) -> int:
    lengths = body.get("summary", {}).get("segment_lengths")
    if not lengths:
        return n
    return math.ceil(max(lengths) * (1.0 + LENGTH_MARGIN))
