"""Real motion capture embedded as example recordings: DeepMimic clips from the pybullet wheel.

The ``pybullet`` wheel (zlib licence, that of bullet3, whose ``data/`` these files are) ships the
humanoid clips of DeepMimic (Peng et al. 2018, "DeepMimic: Example-Guided Deep Reinforcement
Learning of Physics-Based Character Skills"), made by its authors from motion capture of people
(the paper names the CMU and SFU motion capture databases as its sources; the files themselves
carry no per-clip source, only ``Loop`` and ``Frames``). Each example here is one clip as a
recording (``skeleton.npz`` + the pelvis path, the frame clock at the clip's own rate, 30 or
60 Hz), with labelled segments found in the data (tests/motion/test_examples.py checks each
claim against the clip):

- ``mocap-jump``: ``squat`` [0, 36): the pelvis goes down 0.28 m with the feet planted (the
  toes move less than 4 cm; the heels rise a little at the bottom), then ``jump``.
- ``mocap-getup``: ``squat`` [118, 183), the end of getting up from the floor: from a crouch
  (pelvis 0.65 m) down to 0.37 m, the trunk bent over, then up to standing straight (0.88 m),
  still for the last 0.3 s, both feet planted (the toes move less than 4 cm).
- ``mocap-kick``: ``step`` [4, 12) (the left foot steps forward), ``kick`` [10, 35) (the right
  foot rises to 1.28 m and comes down), the feet planted from frame 35 on.
- ``mocap-punch``: ``punch`` [19, 48): a step and a right straight punch (the wrist reaches
  0.8 m from the chest), the person walking in.
- ``mocap-walk``: ``walk``: one walking cycle.

None of the 15 clips keeps both feet planted (toes within 4 cm) for more than 1.07 s (the
getup rise): there is no quiet standing clip and no squat clip as such; the squats here are the
crouch before a jump and the squat that ends getting up from the floor.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, replace
from pathlib import Path

import pybullet_data

from core.errors import ApprenticeError
from core.io import META_FILE, Segment, load_recording, motion_recording, save_recording
from core.motion.deepmimic import read_deepmimic

__all__ = ["MotionExample", "MOTION_EXAMPLES", "EXAMPLES_VERSION", "clip_path",
           "write_motion_examples", "examples_complete"]

EXAMPLES_VERSION = "motion-1"
LICENCE = "zlib (the pybullet wheel's bullet3 licence)"


@dataclass(frozen=True)
class MotionExample:
    """One embedded clip.

    Attributes:
        id: the recording's id.
        clip: the DeepMimic clip (``humanoid3d_<clip>.txt``).
        task: the recording's task.
        labels: its labelled segments, frames of the clip's own rate.
        description: what the person does.
    """

    id: str
    clip: str
    task: str
    labels: tuple[Segment, ...]
    description: str


MOTION_EXAMPLES: tuple[MotionExample, ...] = (
    MotionExample("mocap-jump", "jump", "jump",
                  (Segment("squat", 0, 36), Segment("jump", 36, 107)),
                  "crouches (a squat, toes planted) and jumps forward"),
    MotionExample("mocap-getup", "getup_facedown", "squat",
                  (Segment("squat", 118, 183),),
                  "gets up from lying face down: the last part is a deep squat and the rise"),
    MotionExample("mocap-kick", "kick", "kick",
                  (Segment("step", 4, 12), Segment("kick", 10, 35)),
                  "steps with the left foot and kicks high with the right"),
    MotionExample("mocap-punch", "punch", "boxing", (Segment("punch", 19, 48),),
                  "steps in and throws a right straight punch"),
    MotionExample("mocap-walk", "walk", "walk", (Segment("walk", 0, 39),),
                  "one walking cycle"),
)
"""The embedded clips (module docstring)."""


def clip_path(clip: str) -> Path:
    """Where the pybullet wheel keeps ``humanoid3d_<clip>.txt``."""
    return Path(pybullet_data.getDataPath()) / "data" / "motions" / f"humanoid3d_{clip}.txt"


def _source(example: MotionExample) -> str:
    return (f"DeepMimic clip humanoid3d_{example.clip}.txt (motion capture, Peng et al. 2018) "
            f"from the pybullet wheel's pybullet_data/data/motions; licence {LICENCE}")


def _current(folder: Path) -> bool:
    try:
        meta = json.loads((folder / META_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return False
    return isinstance(meta, dict) and meta.get("extra", {}).get("generator") == EXAMPLES_VERSION


def examples_complete(root: str | os.PathLike[str]) -> bool:
    """Whether every example is under ``root``, written by this version."""
    return all(_current(Path(root) / e.id) for e in MOTION_EXAMPLES)


def write_motion_examples(root: str | os.PathLike[str]) -> list[Path]:
    """Write every example missing (or of another version) under ``root``; return all folders.

    Each is validated when it is written (:func:`core.io.save_recording`, atomically) and
    checked by loading when it is already there.

    Raises:
        ApprenticeError: a clip that cannot be read or a recording that does not validate.
    """
    out = []
    for example in MOTION_EXAMPLES:
        folder = Path(root) / example.id
        if not _current(folder):
            stream = read_deepmimic(clip_path(example.clip))
            rec = motion_recording(stream, rec_id=example.id, task=example.task,
                                   source="generated",
                                   extra={"generator": EXAMPLES_VERSION, "clip": example.clip,
                                          "source": _source(example),
                                          "description": example.description})
            rec = replace(rec, labels=example.labels, label_source="ground_truth")
            folder = save_recording(root, rec, overwrite=True)
        elif load_recording(folder).frame_count < 2:
            raise ApprenticeError(f"example {example.id} at {folder} is damaged")
        out.append(folder)
    return out
