"""Extraction metrics: the thesis's sample-level accuracy, Eq. (76); edit score and F1@k.

A segment is ``(action, start, end)`` in samples, half-open [start, end), as recording labels are.

- Eq. (76): each action j of recording i is extracted on its own and labels every sample "in
  the action" or "not"; N_ji^correct counts samples labelled as the ground truth labels them
  (true positives and true negatives), and

      Accuracy = 1/N_ex sum_i 1/N_a^i sum_j N_ji^correct / T_i.

- Segmental edit score (Lea et al. 2016, 2017): 1 - Levenshtein(pred, true) / max(|pred|,
  |true|) over the sequences of segment labels ordered by start; 1 is a perfect ordering.
- F1@tau (Lea et al. 2017; MS-TCN, Farha & Gall 2019): a predicted segment is a true positive
  when its IoU with a not yet matched true segment of the same label (the one of highest IoU)
  is >= tau, else a false positive; unmatched true segments are false negatives.

All three are fractions in [0, 1] (the literature often prints them x100).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter

__all__ = [
    "Segment",
    "F1_THRESHOLDS",
    "check_segment",
    "segment_mask",
    "action_accuracy",
    "recording_accuracy",
    "extraction_accuracy",
    "segments_from_frame_labels",
    "edit_score",
    "f1_at",
    "SegmentalScores",
    "segmental_scores",
]

Segment = tuple[str, int, int]
F1_THRESHOLDS = (0.10, 0.25, 0.50)


def check_segment(start: int, end: int, n_samples: int) -> tuple[int, int]:
    """Check 0 <= start < end <= n_samples.

    Raises:
        InvalidData: otherwise, naming the bad bounds.
    """
    if not 0 <= start < end <= n_samples:
        raise InvalidData(
            f"segment [{start}, {end}) must satisfy 0 <= start < end <= T = {n_samples}"
        )
    return int(start), int(end)


def segment_mask(start: int, end: int, n_samples: int) -> NDArray[np.bool_]:
    """(T,) True on the samples of [start, end)."""
    s, e = check_segment(start, end, n_samples)
    mask = np.zeros(n_samples, dtype=bool)
    mask[s:e] = True
    return mask


def action_accuracy(
    predicted: tuple[int, int], truth: tuple[int, int], n_samples: int
) -> float:
    """N_ji^correct / T_i for one action of one recording, Eq. (76).

    Args:
        predicted: (start, end) of the extracted segment [samples].
        truth: (start, end) of the ground-truth segment [samples].
        n_samples: T_i.
    """
    pred = segment_mask(*predicted, n_samples)
    true = segment_mask(*truth, n_samples)
    return float(np.mean(pred == true))


def recording_accuracy(
    predicted: Mapping[str, tuple[int, int]],
    truth: Mapping[str, tuple[int, int]],
    n_samples: int,
) -> float:
    """1/N_a sum_j N_j^correct / T of one recording, Eq. (76), over the true actions.

    Raises:
        InvalidData: if an action of the ground truth has no prediction, or there is none.
    """
    if not truth:
        raise InvalidData("the ground truth holds no action")
    missing = sorted(set(truth) - set(predicted))
    if missing:
        raise InvalidData(f"no extraction for actions {missing}; predicted: {sorted(predicted)}")
    return float(np.mean([action_accuracy(predicted[a], truth[a], n_samples) for a in truth]))


def extraction_accuracy(per_recording: ArrayLike) -> float:
    """Eq. (76): the mean over recordings of :func:`recording_accuracy`.

    Raises:
        InvalidData: on an empty list or values outside [0, 1].
    """
    acc = np.asarray(per_recording, dtype=np.float64)
    if acc.ndim != 1 or acc.size == 0 or np.any((acc < 0) | (acc > 1)) or not np.all(
        np.isfinite(acc)
    ):
        raise InvalidData(f"need one accuracy in [0, 1] per recording, got {acc}")
    return float(acc.mean())


def segments_from_frame_labels(labels: Sequence[str], background: str | None = None) -> list:
    """Runs of equal labels as segments ``(action, start, end)``, ``background`` runs dropped."""
    out: list[Segment] = []
    start = 0
    for k in range(1, len(labels) + 1):
        if k == len(labels) or labels[k] != labels[start]:
            if labels[start] != background:
                out.append((str(labels[start]), start, k))
            start = k
    return out


def _levenshtein(a: Sequence[str], b: Sequence[str]) -> int:
    row = np.arange(len(b) + 1)
    for i, x in enumerate(a, start=1):
        prev, row = row, np.empty_like(row)
        row[0] = i
        for j, y in enumerate(b, start=1):
            row[j] = min(prev[j] + 1, row[j - 1] + 1, prev[j - 1] + (x != y))
    return int(row[-1])


def edit_score(predicted: Sequence[Segment], truth: Sequence[Segment]) -> float:
    """Segmental edit score in [0, 1]; segments are ordered by start (then end) first."""
    p = [s[0] for s in sorted(predicted, key=lambda s: (s[1], s[2]))]
    t = [s[0] for s in sorted(truth, key=lambda s: (s[1], s[2]))]
    if not p and not t:
        return 1.0
    return 1.0 - _levenshtein(p, t) / max(len(p), len(t))


def _iou(a: Segment, b: Segment) -> float:
    inter = max(0, min(a[2], b[2]) - max(a[1], b[1]))
    union = max(a[2], b[2]) - min(a[1], b[1])
    return inter / union


def f1_at(predicted: Sequence[Segment], truth: Sequence[Segment], tau: float) -> float:
    """F1@tau in [0, 1] (module docstring); 0 when there is nothing to match on either side.

    Raises:
        InvalidParameter: unless 0 < tau <= 1.
    """
    if not 0.0 < tau <= 1.0:
        raise InvalidParameter(f"tau must lie in (0, 1], got {tau!r}")
    matched = np.zeros(len(truth), dtype=bool)
    tp = 0
    for seg in predicted:
        ious = np.array([_iou(seg, t) if t[0] == seg[0] else 0.0 for t in truth])
        if ious.size == 0:
            continue
        best = int(np.argmax(ious))
        if ious[best] >= tau and not matched[best]:
            matched[best] = True
            tp += 1
    fp, fn = len(predicted) - tp, len(truth) - tp
    return 0.0 if tp == 0 else 2.0 * tp / (2.0 * tp + fp + fn)


@dataclass(frozen=True)
class SegmentalScores:
    """Edit score and F1@{10, 25, 50} of one recording (fractions in [0, 1])."""

    edit: float
    f1_10: float
    f1_25: float
    f1_50: float

    def to_dict(self) -> dict[str, float]:
        """The scores as a JSON-safe dict."""
        return {"edit": self.edit, "f1_10": self.f1_10, "f1_25": self.f1_25, "f1_50": self.f1_50}


def segmental_scores(predicted: Sequence[Segment], truth: Sequence[Segment]) -> SegmentalScores:
    """Edit score and F1 at the literature's three IoU thresholds."""
    f1 = [f1_at(predicted, truth, tau) for tau in F1_THRESHOLDS]
    return SegmentalScores(edit_score(predicted, truth), *f1)
