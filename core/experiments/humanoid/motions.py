"""The built-in motions: what the experiment imitates when no demonstration is given.

Each is a :class:`MotionSource`. ``deepmimic`` motions are segments of real motion-capture
clips of the DeepMimic humanoid (Peng et al. 2018, "DeepMimic"), the ``humanoid3d_*.txt`` files
that the ``pybullet`` wheel ships in ``pybullet_data/data/motions/`` (pybullet: zlib licence;
the clips come from DeepMimic's repository, MIT licence), read by
:func:`core.motion.read_deepmimic`. They are the benchmark's motions:

* ``punch_stance``: after the lunge of the punch clip, the feet planted wide and staggered
  while the right arm stays out and comes back (feet planted);
* ``jump_crouch``: the crouch before the jump clip's take-off, the pelvis 0.27 m down and up
  again with both feet planted (a squat);
* ``kick``: the whole kick clip, the right leg kicking head-high and set down ahead (a kick and
  a step);
* ``walk``: the whole walk clip, two steps (steps).

``scripted`` motions are the sine-made demonstrator of :mod:`core.balance.skeleton` seen by a
simulated 30 Hz tracker: test fixtures and examples.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["MotionSource", "MOTIONS", "SCRIPTED", "CLIPS", "DEEPMIMIC_SOURCE"]

DEEPMIMIC_SOURCE = ("DeepMimic motion capture (Peng et al. 2018), pybullet_data/data/motions/"
                    "{file} from the pybullet wheel (zlib; DeepMimic's clips: MIT)")


@dataclass(frozen=True)
class MotionSource:
    """Where a built-in motion comes from.

    Attributes:
        kind: ``"deepmimic"`` (a clip file of pybullet_data) or ``"scripted"``.
        name: the clip's file name, or the scripted motion's name.
        source: where it comes from, for reports.
        start: the segment's start in the clip [s] (deepmimic).
        end: the segment's end in the clip [s] (deepmimic; 0: the clip's end).
        what: what the segment shows (planted, squat, kick, steps).
    """

    kind: str
    name: str
    source: str
    start: float = 0.0
    end: float = 0.0
    what: str = ""


def _clip(file: str, start: float, end: float, what: str) -> MotionSource:
    span = f", {start:g} to {end:g} s" if end else ""
    return MotionSource("deepmimic", file, DEEPMIMIC_SOURCE.format(file=file) + span,
                        start, end, what)


SCRIPTED = ("boxing", "waving_squat")
CLIPS: dict[str, MotionSource] = {
    "punch_stance": _clip("humanoid3d_punch.txt", 1.0, 1.6, "planted"),
    "jump_crouch": _clip("humanoid3d_jump.txt", 0.0, 0.72, "squat"),
    "kick": _clip("humanoid3d_kick.txt", 0.0, 0.0, "kick"),
    "walk": _clip("humanoid3d_walk.txt", 0.0, 0.0, "steps"),
}
"""The real clips, by the name the config and the benchmark use."""

MOTIONS: dict[str, MotionSource] = {
    **CLIPS,
    **{name: MotionSource("scripted", name, f"scripted demonstrator core.balance.skeleton "
                          f"({name}), simulated 30 Hz tracker", what="scripted")
       for name in SCRIPTED},
}
"""Built-in motion name -> its source."""
