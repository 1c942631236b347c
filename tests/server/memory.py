"""The memory of a server process measured from outside: its peak RSS over a stretch of time."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path


def status_bytes(pid: int, field: str) -> int:
    """A ``/proc/<pid>/status`` size field (``VmRSS``, ``VmHWM``) in bytes."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1]) * 1024
    raise AssertionError(f"no {field} for process {pid}")


class Growth:
    """How much a process's RSS rose above where it started [bytes] (set on exit)."""

    peak: int = 0


@contextmanager
def rss_growth(pid: int, period: float = 0.005) -> Iterator[Growth]:
    """Measure a process's peak RSS growth: its high-water mark reset first, RSS sampled too.

    Writing 5 to ``/proc/<pid>/clear_refs`` resets ``VmHWM`` to the current RSS, so the
    peak read afterwards belongs to the measured stretch.
    """
    Path(f"/proc/{pid}/clear_refs").write_text("5")
    base = status_bytes(pid, "VmRSS")
    growth, peak, stop = Growth(), [base], threading.Event()

    def sample() -> None:
        while not stop.wait(period):
            peak[0] = max(peak[0], status_bytes(pid, "VmRSS"))

    thread = threading.Thread(target=sample, daemon=True)
    thread.start()
    try:
        yield growth
    finally:
        stop.set()
        thread.join()
        growth.peak = max(peak[0], status_bytes(pid, "VmHWM")) - base
