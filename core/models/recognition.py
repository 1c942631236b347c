"""Use a trained model on a recording: its likelihood and the best-scoring windows."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from core.errors import InvalidData, InvalidParameter
from core.io import Recording
from core.semantic import PSM, log_likelihood, score_subsequences

__all__ = ["recognize"]


def recognize(kind: str, body: Mapping[str, Any], rec: Recording, *, top: int = 5,
              min_length: int | None = None, max_length: int | None = None) -> dict[str, Any]:
    """Score a recording with a model and, for a PSM, find the best windows (Eq. (10)).

    Args:
        kind: the model's kind.
        body: the model's JSON body.
        rec: the recording to score.
        top: how many windows to return.
        min_length: shortest window [frames] (default: the PSM's number of states, >= 2).
        max_length: longest window [frames] (default: the whole recording).

    Returns:
        ``{"log_likelihood": L* of the whole recording, "segments": [{start, end,
        log_likelihood}, ...]}``, best first.

    Raises:
        InvalidParameter: the kind cannot recognise, or bad window lengths.
        InvalidData: the recording lacks the events the model reads.
    """
    if kind != "psm":
        raise InvalidParameter(f"recognition is implemented for psm models, not {kind!r}")
    psm = PSM.from_dict(body["psm"])
    if rec.events is None:
        raise InvalidData(f"recording {rec.id!r} has no events to recognise")
    n = len(rec.events)
    lo = min_length or max(2, psm.n_states)
    hi = max_length or n
    if not lo <= hi:
        raise InvalidParameter(f"min_length={lo} must be <= max_length={hi}")
    windows = score_subsequences(psm, rec.events, lo, min(hi, n)).top(top)
    return {
        "log_likelihood": log_likelihood(psm, rec.events),
        "segments": [{"start": s, "end": e, "log_likelihood": v}
                     for s, e, v in windows.as_tuples()],
    }
