"""A worker ends when the process that started it is gone (even after a kill -9)."""

from __future__ import annotations

import os
import threading
import time

__all__ = ["exit_with_parent"]

_watching = threading.Event()
POLL_S = 0.5


def exit_with_parent() -> None:
    """Start (once per process) a thread that exits this process when its parent changes.

    Started once per process: a Ray worker runs many runs one after another.
    """
    if _watching.is_set():
        return
    _watching.set()
    parent = os.getppid()

    def watch() -> None:
        while True:
            time.sleep(POLL_S)
            if os.getppid() != parent:
                os._exit(3)

    threading.Thread(target=watch, name="apprentice-parent-watch", daemon=True).start()
