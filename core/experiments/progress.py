"""Numbered progress reports: the ``on_progress(step, metrics)`` contract of every experiment."""

from __future__ import annotations

from collections.abc import Callable

__all__ = ["ProgressCounter"]


class ProgressCounter:
    """Call ``on_progress(step, metrics)`` with steps numbered 1, 2, 3, ... in order.

    Args:
        on_progress: the caller's callback, or None to report nothing.
    """

    def __init__(self, on_progress: Callable[[int, dict[str, float]], None] | None) -> None:
        self._on_progress = on_progress
        self.step = 0

    def __call__(self, metrics: dict[str, float]) -> None:
        """Report one step."""
        self.step += 1
        if self._on_progress is not None:
            self._on_progress(self.step, metrics)
