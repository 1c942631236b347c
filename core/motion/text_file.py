"""Motion files read as text: sized before a byte is read, then decoded as UTF-8."""

from __future__ import annotations

from pathlib import Path

from core.errors import RecordingFormatError


def check_size(path: Path, max_bytes: int, where: str) -> None:
    """Raise unless ``path`` can be read and holds at most ``max_bytes`` bytes.

    Raises:
        RecordingFormatError: naming ``where``, the size and the limit.
    """
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise RecordingFormatError(f"{where}: cannot be read ({exc})") from exc
    if size > max_bytes:
        raise RecordingFormatError(f"{where}: {size} bytes exceeds the limit of {max_bytes}")


def read_text(path: Path, max_bytes: int, where: str) -> str:
    """The file's text, after :func:`check_size`.

    Raises:
        RecordingFormatError: too large, unreadable, or not UTF-8.
    """
    check_size(path, max_bytes, where)
    try:
        return path.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as exc:
        raise RecordingFormatError(f"{where}: not UTF-8 text ({exc})") from exc
