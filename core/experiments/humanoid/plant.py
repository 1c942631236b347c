"""The G1 in MuJoCo from its standing start: direct copy, balanced transfer, playing references.

*Direct*: q_d is sent to the servos as it is. *Balanced*: the task-priority controller
(Eq. (63)) runs at the control rate and its output q_r is sent instead. Every rollout starts
standing (0.5 s) and blends into the motion (1 s) (:func:`~.demonstration.with_preroll`).
"""

from __future__ import annotations

import time

import numpy as np

from core.balance import BalanceController, Rollout, play_references
from core.balance.controller import Support
from core.balance.support import DOUBLE
from core.experiments.humanoid.demonstration import upsample, with_preroll
from core.experiments.humanoid.measures import measure
from core.experiments.humanoid.results import Measures
from core.experiments.humanoid.scene import MotionScene

__all__ = ["direct", "balanced_references", "play", "rollout"]


def rollout(scene: MotionScene, ref: np.ndarray) -> Rollout:
    """Play references ref (T_c, 23) [rad] open loop from the stance, counted in the tally."""
    scene.tally.rollouts += 1
    return play_references(scene.h, scene.qpos0, ref, scene.rate, fall=scene.fall)


def direct(scene: MotionScene) -> tuple[Measures, Rollout]:
    """The direct copy: q_d upsampled to the servos, no balance control."""
    ref = with_preroll(scene.q0, upsample(scene.q_d, scene.up), scene.rate)
    played = rollout(scene, ref)
    return measure(scene, played, ref[scene.start::scene.up]), played


def balanced_references(scene: MotionScene
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Controller output q_r, its null-space target, CoG shift maps and step times.

    Shapes: q_r and the target (T_c, 23) [rad], the maps (T_c, 23, 2) [rad / m], times (T_c, 2)
    [s]: each step's wall-clock time and its thread's CPU time (the wall time less what other
    processes took of the core meanwhile).
    The null-space target is q_r + (I - J_a^+ J_a)(q_d - q_r): the part of the fidelity gap
    that moves neither the horizontal CoG nor the feet (to first order, Eq. (63)). The CoG shift
    map is J_a^+'s CoG columns (:meth:`BalanceController.com_shift_map`) at each step.
    """
    q_d = with_preroll(scene.q0, upsample(scene.q_d, scene.up), scene.rate)
    qdot_d = np.gradient(q_d, 1.0 / scene.rate, axis=0)
    controller = BalanceController(scene.h, scene.qpos0)
    supports = control_supports(scene, len(q_d))
    out, null, times = np.empty_like(q_d), np.empty_like(q_d), np.empty((len(q_d), 2))
    shift = np.empty((len(q_d), q_d.shape[1], 2))
    for k in range(len(q_d)):
        tic, cpu = time.perf_counter(), time.thread_time()
        out[k] = controller.step(q_d[k], qdot_d[k], 1.0 / scene.rate, supports[k])
        times[k] = time.perf_counter() - tic, time.thread_time() - cpu
        null[k] = out[k] + controller.nullspace_part(q_d[k] - out[k])
        shift[k] = controller.com_shift_map()
    return out, null, shift, times


def control_supports(scene: MotionScene, n: int) -> list[Support | None]:
    """The plan's support at each of the n control steps (None: both feet down throughout).

    Before the motion both feet are down; in double support the CoG is sent over the coming
    stance foot ``scene.lead`` s before a planned lift.
    """
    plan = scene.plan
    if not np.any(plan.phase != DOUBLE):
        return [None] * n
    k = np.clip((np.arange(n) - scene.start) / scene.up, 0, len(plan.phase) - 1)
    phase = np.where(np.arange(n) < scene.start, DOUBLE, plan.phase[np.floor(k).astype(int)])
    swing = np.stack([np.interp(k, np.arange(len(plan.phase)), plan.swing[:, i])
                      for i in range(3)], axis=1)
    ahead = round(scene.lead * scene.rate)
    out: list[Support | None] = []
    for i in range(n):
        coming = phase[i:i + ahead + 1]
        single = coming[coming != DOUBLE]
        shift = phase[i] if phase[i] != DOUBLE or not len(single) else int(single[0])
        out.append(Support(int(phase[i]), int(shift), swing[i]))
    return out


def play(scene: MotionScene, ref: np.ndarray) -> tuple[Measures, Rollout]:
    """Play references ref (T_c, 23) [rad] open loop and measure the motion's samples."""
    played = rollout(scene, ref)
    return measure(scene, played, ref[scene.start::scene.up]), played
