"""Label files: a recording's action segments as JSON or CSV, written and read back.

JSON is ``{"recording": id, "segments": [{"action", "start", "end"}, ...]}`` (the body of
``GET /api/recordings/{id}/labels``). CSV has the header ``action,start,end`` and one segment a
row. Frames are on the frame clock, half-open (:mod:`core.io.labels`). Reading checks the size
first (:data:`MAX_LABEL_FILE_BYTES`), then every row, and names the row that is wrong.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from typing import Literal

from core.errors import InvalidData, InvalidParameter
from core.io.labels import Segment, segment_from_json

__all__ = ["LABEL_FORMATS", "MAX_LABEL_FILE_BYTES", "MAX_LABEL_ROWS", "write_labels",
           "read_labels"]

LabelFormat = Literal["json", "csv"]
LABEL_FORMATS: tuple[LabelFormat, ...] = ("json", "csv")
MAX_LABEL_FILE_BYTES = 2_000_000
"""The largest label file read [bytes]."""
MAX_LABEL_ROWS = 20_000
"""The most segments a label file may hold."""
_HEADER = ("action", "start", "end")


def _check_format(fmt: str) -> LabelFormat:
    if fmt not in LABEL_FORMATS:
        raise InvalidParameter(f"label format {fmt!r} is not one of {', '.join(LABEL_FORMATS)}")
    return fmt


def write_labels(recording_id: str, segments: Sequence[Segment], fmt: str) -> str:
    """The segments of ``recording_id`` as the text of a ``fmt`` (``json`` or ``csv``) file."""
    if _check_format(fmt) == "json":
        return json.dumps({"recording": recording_id,
                           "segments": [s.to_json() for s in segments]}, indent=1) + "\n"
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(_HEADER)
    writer.writerows((s.action, s.start, s.end) for s in segments)
    return out.getvalue()


def read_labels(data: bytes, fmt: str) -> list[Segment]:
    """Segments from the bytes of a ``json`` or ``csv`` label file.

    They are not yet checked against a recording's length (:func:`core.io.labels.check_segments`
    does that).

    Raises:
        InvalidParameter: an unknown format.
        InvalidData: too large, not UTF-8, not the format, or a bad row (named by its number).
    """
    fmt = _check_format(fmt)
    if len(data) > MAX_LABEL_FILE_BYTES:
        raise InvalidData(f"a label file of {len(data)} bytes is larger than the "
                          f"{MAX_LABEL_FILE_BYTES} allowed")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InvalidData(f"a label file must be UTF-8 text: {exc}") from None
    items = _json_items(text) if fmt == "json" else _csv_items(text)
    if len(items) > MAX_LABEL_ROWS:
        raise InvalidData(f"{len(items)} segments is more than the {MAX_LABEL_ROWS} allowed")
    return [segment_from_json(item, f"segment {i}") for i, item in enumerate(items)]


def _json_items(text: str) -> list[object]:
    try:
        doc = json.loads(text)
    except RecursionError:
        raise InvalidData("the label file's JSON is nested too deeply") from None
    except ValueError as exc:  # not JSON, or an integer of thousands of digits
        raise InvalidData(f"the label file is not JSON: {str(exc)[:200]}") from None
    if isinstance(doc, dict):
        doc = doc.get("segments")
    if not isinstance(doc, list):
        raise InvalidData('a JSON label file is {"segments": [{action, start, end}, ...]} '
                          "or that list itself")
    return doc


def _csv_items(text: str) -> list[object]:
    rows = [r for r in csv.reader(io.StringIO(text)) if any(c.strip() for c in r)]
    if not rows or tuple(c.strip().lower() for c in rows[0]) != _HEADER:
        raise InvalidData(f"a CSV label file starts with the header {','.join(_HEADER)}, got "
                          f"{','.join(rows[0]) if rows else 'nothing'!r}")
    items: list[object] = []
    for n, row in enumerate(rows[1:], start=2):
        if len(row) != 3:
            raise InvalidData(f"CSV line {n} has {len(row)} fields, not 3: {row!r}")
        action, start, end = (c.strip() for c in row)
        try:
            items.append({"action": action, "start": int(start), "end": int(end)})
        except ValueError:
            raise InvalidData(f"CSV line {n}: start and end must be integer frames, got "
                              f"{start!r}, {end!r}") from None
    return items
