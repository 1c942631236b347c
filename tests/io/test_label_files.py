"""Label files: JSON and CSV written and read back, bad files refused with the row named."""

from __future__ import annotations

import json

import pytest

from core.errors import InvalidData, InvalidParameter
from core.io.label_files import MAX_LABEL_FILE_BYTES, read_labels, write_labels
from core.io.labels import Segment

SEGMENTS = [Segment("pour tea", 100, 239), Segment("pour tea", 280, 300), Segment("reach", 0, 12)]


@pytest.mark.parametrize("fmt", ["json", "csv"])
def test_a_written_file_reads_back_the_same_segments(fmt: str) -> None:
    assert read_labels(write_labels("cup-01", SEGMENTS, fmt).encode(), fmt) == SEGMENTS


def test_the_files_hold_what_their_formats_say() -> None:
    doc = json.loads(write_labels("cup-01", SEGMENTS[:1], "json"))
    assert doc == {"recording": "cup-01",
                   "segments": [{"action": "pour tea", "start": 100, "end": 239}]}
    assert write_labels("cup-01", SEGMENTS[:1], "csv") == "action,start,end\npour tea,100,239\n"
    # a spreadsheet's CSV (BOM, CRLF, blank line) and a bare JSON list read too
    assert read_labels(b"\xef\xbb\xbfaction,start,end\r\nreach,0,12\r\n\r\n", "csv") == [
        Segment("reach", 0, 12)]
    assert read_labels(b'[{"action": "reach", "start": 0, "end": 12}]', "json") == [
        Segment("reach", 0, 12)]


@pytest.mark.parametrize(("data", "fmt", "message"), [
    (b"action,start,end\nreach,0,x\n", "csv", "line 2"),
    (b"action,start\nreach,0\n", "csv", "header"),
    (b"action,start,end\nreach,0\n", "csv", "line 2 has 2 fields"),
    (b"action,start,end\nbad  name,0,4\n", "csv", "not a valid name"),
    (b'{"segments": [{"action": "reach", "start": 0}]}', "json", "segment 0"),
    (b"{not json", "json", "not JSON"),
    (b"\xff\xfe", "csv", "UTF-8"),
    (b"[" * 200_000 + b"]" * 200_000, "json", "nested too deeply"),
    (b'[{"action": "reach", "start": ' + b"9" * 5000 + b', "end": 3}]', "json", "not JSON"),
    (b"action,start,end\nreach," + b"9" * 5000 + b",3\n", "csv", "line 2"),
    (b" " * (MAX_LABEL_FILE_BYTES + 1), "json", "larger than"),
])
def test_a_bad_file_is_refused_naming_the_problem(data: bytes, fmt: str, message: str) -> None:
    with pytest.raises(InvalidData, match=message):
        read_labels(data, fmt)


def test_an_unknown_format_is_refused() -> None:
    with pytest.raises(InvalidParameter, match="xlsx"):
        write_labels("cup-01", SEGMENTS, "xlsx")
