"""A scripted demonstration: hand waypoints joined by minimum-jerk segments, grasps, labels.

A plan is a list of hand waypoints (arrival time [s], position [m], orientation w, x, y, z) joined
by minimum-jerk segments, each with an optional sideways bump ``b sin(pi s)`` that bends the path;
grasp windows during which the held object is welded to the hand; and for pouring an emission
window during which particles leave the spout. :class:`PlanBuilder` and the shared phases
(:func:`reach`, :func:`withdraw`) build the task scripts of :mod:`core.sim.kitchen.motions`.

Action names (three per task, the thesis's reach / main action / withdraw):

====== ============================
task   actions
====== ============================
milk   reach, pour, withdraw
cereal reach, pour, withdraw
box    reach, open, withdraw
bottle reach, unscrew, withdraw
peg    reach, insert, withdraw
====== ============================

Ground-truth segments: ``reach`` ends shortly (0.1-0.3 s) after the first grasp, ``withdraw``
starts shortly (0.1-0.3 s) before the last release, the main action lies between.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.sim.kitchen.hand import R_SIDE, quat_of_matrix, rot_z, slerp

__all__ = ["ACTIONS", "Waypoint", "DemoPlan", "PlanBuilder", "min_jerk", "hand_pose", "reach",
           "withdraw", "start_position", "action_segments"]

ACTIONS: dict[str, tuple[str, str, str]] = {
    "milk": ("reach", "pour", "withdraw"),
    "cereal": ("reach", "pour", "withdraw"),
    "box": ("reach", "open", "withdraw"),
    "bottle": ("reach", "unscrew", "withdraw"),
    "peg": ("reach", "insert", "withdraw"),
}


@dataclass(frozen=True)
class Waypoint:
    """The hand arrives at ``pos`` (3,) [m] with ``quat`` (4,) at time ``t`` [s].

    ``bump`` (3,) [m] bends the segment that ends here: offset ``bump * sin(pi s)``.
    """

    t: float
    pos: NDArray[np.float64]
    quat: NDArray[np.float64]
    bump: NDArray[np.float64]


@dataclass(frozen=True)
class DemoPlan:
    """A scripted demonstration.

    Attributes:
        task: task name.
        obj: the grasped object.
        waypoints: hand waypoints, increasing in time, the first at t = 0.
        grasps: (t_on, t_off) [s] windows in which ``obj`` is welded to the hand.
        emit: (t_on, t_off) [s] particle emission window, or None.
        segments: ((action, t_start, t_end), ...) [s], contiguous, covering [0, duration).
        duration: length of the demonstration [s].
        speed: the speed factor drawn (1 = nominal; durations are divided by it).
    """

    task: str
    obj: str
    waypoints: tuple[Waypoint, ...]
    grasps: tuple[tuple[float, float], ...]
    emit: tuple[float, float] | None
    segments: tuple[tuple[str, float, float], ...]
    duration: float
    speed: float


def min_jerk(tau: float) -> float:
    """Minimum-jerk progress s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 for tau in [0, 1]."""
    tau = min(max(tau, 0.0), 1.0)
    return tau**3 * (10 - 15 * tau + 6 * tau * tau)


def hand_pose(plan: DemoPlan, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Hand position (3,) [m] and quaternion (4,) at time t [s] (held at the ends)."""
    wps = plan.waypoints
    if t <= wps[0].t:
        return wps[0].pos.copy(), wps[0].quat.copy()
    for a, b in zip(wps, wps[1:], strict=False):
        if t < b.t:
            s = min_jerk((t - a.t) / (b.t - a.t))
            pos = a.pos + (b.pos - a.pos) * s + b.bump * math.sin(math.pi * s)
            return pos, slerp(a.quat, b.quat, s)
    return wps[-1].pos.copy(), wps[-1].quat.copy()


class PlanBuilder:
    """Accumulates waypoints; durations are nominal seconds divided by the speed factor.

    Args:
        pos: the start position (3,) [m].
        rot: the start orientation (3, 3).
        speed: the speed factor (nominal durations are divided by it; waits are not).
    """

    def __init__(self, pos: ArrayLike, rot: NDArray, speed: float) -> None:
        self.speed = speed
        self.wps = [Waypoint(0.0, np.asarray(pos, float), quat_of_matrix(rot), np.zeros(3))]

    @property
    def t(self) -> float:
        """The last waypoint's time [s]."""
        return self.wps[-1].t

    @property
    def pos(self) -> NDArray[np.float64]:
        """The last waypoint's position (3,) [m]."""
        return self.wps[-1].pos

    def move(self, pos: ArrayLike, rot: NDArray | None = None, dur: float | None = None,
             bump: ArrayLike | None = None) -> float:
        """Move to ``pos`` (3,) [m] (turning to ``rot``) in ``dur`` nominal seconds.

        Without ``dur`` the move takes 0.3 s plus 1.25 s per metre. Returns the arrival time.
        """
        pos = np.asarray(pos, float)
        if dur is None:
            dur = 0.3 + float(np.linalg.norm(pos - self.pos)) / 0.8
        quat = self.wps[-1].quat if rot is None else quat_of_matrix(rot)
        b = np.zeros(3) if bump is None else np.asarray(bump, float)
        self.wps.append(Waypoint(self.t + dur / self.speed, pos, quat, b))
        return self.t

    def wait(self, dur: float) -> float:
        """Stay ``dur`` seconds (not scaled by the speed); returns the time it ends."""
        if dur > 1e-6:
            last = self.wps[-1]
            self.wps.append(Waypoint(self.t + dur, last.pos.copy(), last.quat.copy(), np.zeros(3)))
        return self.t


def reach(b: PlanBuilder, pre: NDArray, grasp: NDArray, rot: NDArray,
           rng: np.random.Generator) -> float:
    """Start out of view, bend, maybe hesitate, approach and stop on the object."""
    bump = np.array([rng.uniform(-0.03, 0.03), rng.uniform(-0.08, 0.08), rng.uniform(0.0, 0.12)])
    if rng.random() < 0.4:  # hesitation half way: stop (and sometimes step back)
        mid = b.pos + rng.uniform(0.45, 0.7) * (pre - b.pos)
        b.move(mid, rot_z(rng.uniform(-0.3, 0.3)) @ rot, bump=bump * 0.5)
        b.wait(rng.uniform(0.15, 0.5))
        if rng.random() < 0.5:
            b.move(mid + (b.wps[0].pos - mid) * 0.12, dur=0.35)
        b.move(pre, rot)
    else:
        b.move(pre, rot, bump=bump)
    b.wait(rng.uniform(0.0, 0.35))
    return b.move(grasp, rot, dur=rng.uniform(0.3, 0.5))


def withdraw(b: PlanBuilder, retreat: NDArray, rng: np.random.Generator) -> float:
    """Let go, back off by ``retreat`` (3,) [m], leave the view; returns the end time."""
    b.wait(rng.uniform(0.0, 0.3))
    b.move(b.pos + retreat, dur=rng.uniform(0.4, 0.6))
    end = np.array([rng.uniform(0.62, 0.7), rng.uniform(0.25, 0.45), rng.uniform(0.35, 0.5)])
    b.move(end, rot_z(rng.uniform(-0.3, 0.3)) @ R_SIDE,
           bump=np.array([0.0, rng.uniform(-0.06, 0.06), rng.uniform(0.0, 0.1)]))
    return b.wait(rng.uniform(0.2, 0.4))


def start_position(rng: np.random.Generator) -> NDArray[np.float64]:
    """A random start of the hand (3,) [m], out of view behind and right of the table."""
    return np.array([rng.uniform(0.7, 0.8), rng.uniform(0.2, 0.45), rng.uniform(0.3, 0.45)])


def action_segments(task: str, g0: float, r1: float, end: float,
                    rng: np.random.Generator) -> tuple[tuple[str, float, float], ...]:
    """The ground-truth segments [s] of ``task``, contiguous over [0, ``end``).

    ``reach`` ends shortly after the first grasp ``g0``, ``withdraw`` starts shortly before the
    last release ``r1``, the main action lies between.
    """
    a = ACTIONS[task]
    e1, e2 = g0 + rng.uniform(0.1, 0.3), r1 - rng.uniform(0.1, 0.3)
    return ((a[0], 0.0, e1), (a[1], e1, e2), (a[2], e2, end))
