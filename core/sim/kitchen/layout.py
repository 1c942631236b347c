"""Where the objects of one kitchen task stand on the table: :class:`Layout`, sampled per demo.

Only the objects of one task (plus clutter for ``peg``) are in a scene, as in the thesis's
recordings; their placement varies by a few centimetres per demonstration.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from core.errors import InvalidParameter
from core.io import KITCHEN_TASKS

__all__ = ["TASK_OBJECTS", "Layout", "sample_layout", "check_task"]

TASK_OBJECTS: dict[str, tuple[str, ...]] = {
    "milk": ("milkbox", "bowl", "milk"),
    "cereal": ("cerealbox", "bowl", "cereal"),
    "box": ("chocobox", "lid"),
    "bottle": ("bottle", "cap"),
    "peg": ("peg", "board"),
}
"""The bodies of each task's scene (``milk`` and ``cereal`` name the particles)."""


@dataclass(frozen=True)
class Layout:
    """Where the objects of one task stand on the table (x, y) [m], yaw [rad], and extras.

    Attributes:
        task: task name.
        objects: ``{object: (x, y, yaw)}`` for the task's objects.
        clutter: ``[(kind, x, y, yaw, colour_index)]`` of static clutter (peg task).
        n_particles: number of milk or cereal particles (0 for other tasks).
    """

    task: str
    objects: dict[str, tuple[float, float, float]]
    clutter: tuple[tuple[str, float, float, float, int], ...] = ()
    n_particles: int = 0


def _jitter(rng: np.random.Generator, scale: float) -> float:
    return float(rng.uniform(-scale, scale))


def sample_layout(task: str, rng: np.random.Generator) -> Layout:
    """Random object placement for ``task`` (a few centimetres of variation per object).

    Raises:
        InvalidParameter: unknown task.
    """
    check_task(task)
    j = lambda s: _jitter(rng, s)  # noqa: E731
    if task in ("milk", "cereal"):
        objs = {
            f"{'milk' if task == 'milk' else 'cereal'}box": (0.12 + j(0.04), 0.02 + j(0.04), 0.0),
            "bowl": (-0.12 + j(0.04), 0.0 + j(0.04), 0.0),
        }
        n = 70 if task == "milk" else 45
        return Layout(task, objs, (), n)
    if task == "box":
        return Layout(task, {"chocobox": (0.0 + j(0.05), 0.02 + j(0.04), j(0.3))})
    if task == "bottle":
        return Layout(task, {"bottle": (0.02 + j(0.05), 0.02 + j(0.04), 0.0)})
    objs = {"peg": (0.15 + j(0.04), -0.02 + j(0.04), j(0.3)),
            "board": (-0.08 + j(0.04), 0.04 + j(0.03), 0.0)}
    return Layout(task, objs, _sample_clutter(rng), 0)


def _sample_clutter(rng: np.random.Generator) -> tuple[tuple[str, float, float, float, int], ...]:
    kinds = ("cable", "cable", "screwdriver", "wrench", "pliers")
    spots = [(-0.3, -0.12), (0.32, 0.16), (-0.28, 0.2), (0.3, -0.16), (0.05, 0.24)]
    order = rng.permutation(len(spots))
    out = []
    for kind, idx in zip(kinds, order, strict=True):
        x, y = spots[idx]
        out.append((kind, x + _jitter(rng, 0.03), y + _jitter(rng, 0.02), _jitter(rng, math.pi),
                    int(rng.integers(0, 4))))
    return tuple(out)


def check_task(task: str) -> None:
    """Raise InvalidParameter unless ``task`` is one of ``core.io.KITCHEN_TASKS``."""
    if task not in KITCHEN_TASKS:
        raise InvalidParameter(f"task {task!r} is unknown; kitchen tasks: {KITCHEN_TASKS}")
