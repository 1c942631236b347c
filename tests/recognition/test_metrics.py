"""Metrics: Eq. (76) on hand-made labelings, edit score and F1@k on worked examples."""

from __future__ import annotations

import pytest

from core.errors import InvalidData, InvalidParameter
from core.recognition import (
    action_accuracy,
    edit_score,
    extraction_accuracy,
    f1_at,
    recording_accuracy,
    segmental_scores,
    segments_from_frame_labels,
)

TRUTH = {"reach": (0, 3), "pour": (3, 7), "withdraw": (7, 10)}


def test_accuracy_76_of_hand_made_labelings() -> None:
    # recording 1, T = 10: reach one sample too long (9 of 10 right), pour exact (10 of 10),
    # withdraw starts one late (9 of 10): (0.9 + 1.0 + 0.9) / 3
    first = {"reach": (0, 4), "pour": (3, 7), "withdraw": (8, 10)}
    assert recording_accuracy(first, TRUTH, 10) == pytest.approx(2.8 / 3)
    # recording 2, T = 20: reach [0, 5) found as [10, 15): 10 wrong samples -> 10/20;
    # pour [5, 15) found as [5, 15) -> 1; withdraw [15, 20) found as [14, 20) -> 19/20
    second = {"reach": (10, 15), "pour": (5, 15), "withdraw": (14, 20)}
    truth2 = {"reach": (0, 5), "pour": (5, 15), "withdraw": (15, 20)}
    assert recording_accuracy(second, truth2, 20) == pytest.approx((0.5 + 1.0 + 0.95) / 3)
    both = extraction_accuracy([recording_accuracy(first, TRUTH, 10),
                                recording_accuracy(second, truth2, 20)])
    assert both == pytest.approx((2.8 / 3 + 2.45 / 3) / 2)


def test_disjoint_segments_count_true_negatives() -> None:
    # truth [0, 2), prediction [8, 10) of T = 10: 4 samples wrong, 6 true negatives right
    assert action_accuracy((8, 10), (0, 2), 10) == pytest.approx(0.6)


def test_edit_score_worked_example() -> None:
    truth = [("reach", 0, 3), ("pour", 3, 7), ("withdraw", 7, 10)]
    assert edit_score(truth, truth) == 1.0
    # one substitution out of three segments
    assert edit_score([("reach", 0, 3), ("reach", 3, 7), ("withdraw", 7, 10)], truth) == (
        pytest.approx(2 / 3)
    )
    # one insertion: 4 predicted segments, distance 1 -> 1 - 1/4
    extra = [("reach", 0, 2), ("pour", 2, 3), ("pour", 3, 7), ("withdraw", 7, 10)]
    assert edit_score(extra, truth) == pytest.approx(0.75)


def test_f1_worked_example() -> None:
    truth = [("reach", 0, 10), ("pour", 10, 20)]
    # reach IoU = 5/10 = 0.5, pour IoU = 2/18
    pred = [("reach", 0, 5), ("pour", 12, 14), ("pour", 15, 30)]
    # at 0.5: reach TP; pour [12,14) IoU 0.2 -> FP; [15,30) IoU 5/20 -> FP; FN = 1
    assert f1_at(pred, truth, 0.5) == pytest.approx(2 * 1 / (2 * 1 + 2 + 1))
    # at 0.25: reach TP; [12,14) best IoU 0.2 < 0.25 FP; [15,30) IoU 0.25 TP -> tp 2 fp 1 fn 0
    assert f1_at(pred, truth, 0.25) == pytest.approx(4 / 5)
    scores = segmental_scores(pred, truth)
    assert scores.f1_50 == f1_at(pred, truth, 0.5) and scores.f1_10 == f1_at(pred, truth, 0.1)


def test_segments_from_frame_labels() -> None:
    labels = ["bg", "a", "a", "bg", "b", "b", "b"]
    assert segments_from_frame_labels(labels, "bg") == [("a", 1, 3), ("b", 4, 7)]


def test_bad_input_raises() -> None:
    with pytest.raises(InvalidData, match="segment"):
        action_accuracy((5, 5), (0, 2), 10)
    with pytest.raises(InvalidData, match="pour"):
        recording_accuracy({"reach": (0, 3), "withdraw": (7, 10)}, TRUTH, 10)
    with pytest.raises(InvalidParameter, match="tau"):
        f1_at([], [], 0.0)
