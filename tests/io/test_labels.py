"""The one rule for task and action names, and the checks a set of segments obeys."""

from __future__ import annotations

import pytest

from core.errors import InvalidData
from core.io.labels import Segment, check_name, check_segments, is_valid_name, segment_from_json


@pytest.mark.parametrize("name", ["reach", "pour tea", "Grasp-2", "a", "x_y", "9", "a" * 64])
def test_names_the_rule_accepts(name: str) -> None:
    assert is_valid_name(name) and check_name(name) == name


@pytest.mark.parametrize("name", ["", " a", "a ", "a  b", "a/b", "a" * 65, "é", "a\x00", 3, None])
def test_names_the_rule_refuses(name: object) -> None:
    assert not is_valid_name(name)
    with pytest.raises(InvalidData, match="not a valid name"):
        check_name(name, "action")


def test_segments_sorted_and_touching_allowed() -> None:
    out = check_segments([Segment("b", 5, 9), Segment("a", 0, 5), Segment("a", 5, 7)], 10)
    assert out == [Segment("a", 0, 5), Segment("a", 5, 7), Segment("b", 5, 9)]


@pytest.mark.parametrize(("segments", "words"), [
    ([Segment("a", 0, 5), Segment("a", 4, 8)], "overlap"),
    ([Segment("a", 3, 3)], "0 <= start < end <= 10"),
    ([Segment("a", 8, 11)], "0 <= start < end <= 10"),
    ([Segment("a b ", 0, 1)], "not a valid name"),
])
def test_bad_segments_are_refused(segments: list[Segment], words: str) -> None:
    with pytest.raises(InvalidData, match=words):
        check_segments(segments, 10)


def test_segment_from_json_checks_keys_and_types() -> None:
    assert segment_from_json({"action": "pour tea", "start": 1, "end": 4}) == Segment(
        "pour tea", 1, 4)
    with pytest.raises(InvalidData, match="must be an integer"):
        segment_from_json({"action": "a", "start": True, "end": 4})
    with pytest.raises(InvalidData, match="must be"):
        segment_from_json({"action": "a", "start": 1})
