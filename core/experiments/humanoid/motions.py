"""The built-in motions: what the experiment imitates when no demonstration is given.

Each is a :class:`MotionSource`: ``scripted`` motions are the sine-made demonstrator of
:mod:`core.balance.skeleton` seen by a simulated 30 Hz tracker (test fixtures and examples).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MotionSource", "MOTIONS", "SCRIPTED"]


@dataclass(frozen=True)
class MotionSource:
    """Where a built-in motion comes from.

    Attributes:
        kind: ``"scripted"`` (core.balance.skeleton).
        name: the motion's name in its source.
        source: where it comes from, for reports.
    """

    kind: str
    name: str
    source: str


SCRIPTED = ("boxing", "waving_squat")

MOTIONS: dict[str, MotionSource] = {
    name: MotionSource("scripted", name, f"scripted demonstrator core.balance.skeleton "
                       f"({name}), simulated 30 Hz tracker")
    for name in SCRIPTED
}
"""Built-in motion name -> its source."""
