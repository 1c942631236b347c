"""The arm executes K commanded motions in time chunks, each rollout only up to its own horizon.

A batch of rollouts of different durations, simulated as one ``mujoco.rollout`` call to the
longest horizon, spends most of its MuJoCo steps on rollouts already finished, and keeps every
step's state and sensors of all of them in memory. :func:`execute_chunked` runs the batch in
chunks of at most :data:`CHUNK_STEPS` arm steps, each chunk one ``mujoco.rollout`` call of the
rollouts still within their horizon, started from the state the previous chunk ended in (the
rollout is deterministic and the state complete, so a rollout gives the same steps in any
chunking; tests/experiments/test_liquid.py compares a batch with its rollouts one by one). The
chunks end at every rollout's horizon, so no step past a horizon is simulated, and of each
chunk only what the plant reads is kept: the cup's specific force averaged over each slosh step
and the running maxima of the joint speeds, torques, tilt and tracking error.

Safety stop (the iiwa monitors its axis speeds): when a joint's speed exceeds its limit, from
the next step on the servos hold the commanded pose of that instant (q'_ref = 0, gravity
feed-forward) with whatever torque they have, i.e. the arm brakes as hard as its motors allow;
the rest of that chunk is simulated again from the stop with that reference, and so are the
later chunks. Only the first excess stops a rollout.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import mujoco.rollout
import numpy as np

from core.sim.cup_arm import IIWA14_TORQUE_LIMIT, IIWA14_VELOCITY_LIMIT, CupArm

__all__ = ["CHUNK_STEPS", "ArmSummary", "Reference", "execute_chunked"]

CHUNK_STEPS = 1000
"""Arm steps per ``mujoco.rollout`` call at most (rounded down to whole slosh steps; the chunks
also end at every rollout's horizon)."""

Reference = Callable[[np.ndarray, int, int], dict[str, np.ndarray]]
"""(rows (L,), start, stop) -> the commanded "q", "qd", "tau_ff", "cup", "gravity" of those
rollouts over arm steps start .. stop - 1, each (L, stop - start, .)."""


@dataclass(frozen=True)
class ArmSummary:
    """What K executed motions did, each over its own horizon.

    Attributes:
        specific_force: (K, n, 3) the cup's accelerometer a - g in the cup's frame, averaged
            over each slosh step (``substeps`` arm steps) [m/s^2]; past a rollout's horizon it
            reads the upright cup at rest, (0, 0, 9.81).
        stop: (K,) arm step from which the servos hold (the safety stop), or the horizon.
        steps: (K,) MuJoCo arm steps of each rollout: its horizon (after a safety stop the
            rest of the stop's chunk is simulated again, at most ``CHUNK_STEPS``, not counted).
        velocity_ratio: (K,) max |q'| / the iiwa 14's joint velocity limit.
        torque_ratio: (K,) max |tau| / the torque limit (1: a motor saturated).
        tracking_error: (K,) largest distance of the executed cup from the commanded one, up to
            the stop [m].
        max_tilt: (K,) largest tilt of the cup's axis from the vertical [rad].
    """

    specific_force: np.ndarray
    stop: np.ndarray
    steps: np.ndarray
    velocity_ratio: np.ndarray
    torque_ratio: np.ndarray
    tracking_error: np.ndarray
    max_tilt: np.ndarray


def execute_chunked(arm: CupArm, reference: Reference, arm_steps: np.ndarray, substeps: int,
                    q0: np.ndarray, threads: int) -> ArmSummary:
    """Run K references on the arm's servos from rest, rollout k for ``arm_steps[k]`` steps.

    Args:
        arm: the arm.
        reference: the commanded motion of any rollouts over any span of arm steps.
        arm_steps: (K,) horizon of each rollout in arm steps (multiples of ``substeps``).
        substeps: arm steps per slosh step.
        q0: (7,) the joint angles at rest at the start [rad].
        threads: MuJoCo rollout threads (results do not depend on it).

    Returns:
        The slosh-step forces and the running figures of every rollout.
    """
    arm_steps = np.asarray(arm_steps, int)
    k, total = len(arm_steps), int(arm_steps.max())
    run = _Chunks(arm, reference, arm_steps, substeps, threads, k, total)
    state = arm._initial_states(np.broadcast_to(np.asarray(q0, float), (k, 7)))
    grid = max(1, CHUNK_STEPS // substeps) * substeps  # chunks hold whole slosh steps
    bounds = np.unique(np.concatenate([np.arange(0, total, grid), arm_steps, [total]]))
    for a, b in zip(bounds[:-1].tolist(), bounds[1:].tolist(), strict=True):
        live = np.flatnonzero(arm_steps > a)
        state[live] = run.chunk(live, state[live], a, b)
    return ArmSummary(run.force, run.stop, run.steps, run.velocity, run.torque, run.track,
                      run.tilt)


class _Chunks:
    """The running state of :func:`execute_chunked`: one chunk of the live rollouts at a time."""

    def __init__(self, arm: CupArm, reference: Reference, arm_steps: np.ndarray, substeps: int,
                 threads: int, k: int, total: int) -> None:
        self.arm, self.reference = arm, reference
        self.arm_steps, self.substeps = arm_steps, substeps
        self.datas = [mujoco.MjData(arm.model) for _ in range(max(1, min(threads, k)))]
        self.force = np.zeros((k, total // substeps, 3))
        self.force[..., 2] = 9.81
        self.stop = arm_steps.copy()
        self.steps = arm_steps.copy()
        self.hold = np.zeros((k, arm.model.nu))
        self.velocity, self.torque, self.track, self.tilt = (np.zeros(k) for _ in range(4))
        self.last_cup = np.zeros((k, 3))  # the commanded cup at the last step of the chunk

    def rollout(self, state: np.ndarray, ctrl: np.ndarray) -> tuple[list[np.ndarray], np.ndarray]:
        """L rollouts from ``state`` (L, nstate) under ``ctrl`` (L, n, nu).

        Returns:
            What the arm did, (L, n, .) each: q', torque, specific force, cup position and
            axis (:class:`~core.sim.cup_arm.ArmRun`; arrays of this call's own, free to
            change), and the state after each step (L, n, nstate).
        """
        datas = self.datas[: min(len(self.datas), len(state))]
        st, se = mujoco.rollout.rollout(self.arm.model, datas, state, ctrl,
                                        persistent_pool=len(datas) > 1)
        return list(self.arm._readings(st, se)), st

    def chunk(self, live: np.ndarray, state: np.ndarray, a: int, b: int) -> np.ndarray:
        """Run the live rollouts over steps a .. b - 1; their states after step b - 1."""
        ref = self.reference(live, a, b)
        ctrl = self.arm.servo_ctrl(ref["q"], ref["qd"], ref["tau_ff"])
        held = self.stop[live] < self.arm_steps[live]
        ctrl[held] = self.hold[live[held], None]
        readings, states = self.rollout(state, ctrl)
        qd, torque, force, cup, axis = readings
        over = np.any(np.abs(qd) > IIWA14_VELOCITY_LIMIT, axis=2)
        over[held] = False
        end = states[:, -1].copy()
        for j in np.flatnonzero(over.any(axis=1)):
            i = int(np.argmax(over[j]))
            row = live[j]
            if a + i + 1 >= self.arm_steps[row]:
                continue  # the excess at the horizon's last step stops nothing
            self._safety_stop(row, a + i + 1)
            if a + i + 1 < b:  # the rest of the chunk again, holding from the stop
                again, again_states = self.rollout(states[j, i][None], np.repeat(
                    self.hold[row][None, None], b - a - i - 1, axis=1))
                for arr, new in zip(readings, again, strict=True):
                    arr[j, i + 1:] = new[0]
                end[j] = again_states[0, -1]
        self._read(live, a, b, ref["cup"], qd, torque, force, cup, axis)
        return end

    def _safety_stop(self, row: int, step: int) -> None:
        """Rollout ``row`` holds the commanded pose of ``step`` from then on."""
        r = self.reference(np.array([row]), step, step + 1)
        self.hold[row] = self.arm.servo_ctrl(r["q"][0, 0], np.zeros(7), r["gravity"][0, 0])
        self.stop[row] = step

    def _read(self, live: np.ndarray, a: int, b: int, ref_cup: np.ndarray, qd: np.ndarray,
              torque: np.ndarray, force: np.ndarray, cup: np.ndarray, axis: np.ndarray) -> None:
        """Fold the chunk's steps into the running figures of its rollouts."""
        s = self.substeps
        n = b - a
        self.force[live, a // s: b // s] = force.reshape(len(live), n // s, s, 3).mean(axis=2)
        ratio = lambda x, lim: np.max(np.abs(x) / lim, axis=2).max(axis=1)  # noqa: E731
        self.velocity[live] = np.maximum(self.velocity[live], ratio(qd, IIWA14_VELOCITY_LIMIT))
        self.torque[live] = np.maximum(self.torque[live], ratio(torque, IIWA14_TORQUE_LIMIT))
        # arccos falls monotonically: the largest tilt is the arccos of the lowest axis z
        tilt = np.arccos(np.clip(axis[..., 2].min(axis=1), -1.0, 1.0))
        self.tilt[live] = np.maximum(self.tilt[live], tilt)
        # the cup after step t (the sensor at step t + 1) against the command of step t
        if a == 0:
            t, err = np.arange(1, n) - 1, np.linalg.norm(cup[:, 1:] - ref_cup[:, :-1], axis=2)
        else:
            prev = np.concatenate([self.last_cup[live, None], ref_cup[:, :-1]], axis=1)
            t, err = np.arange(a, b) - 1, np.linalg.norm(cup - prev, axis=2)
        until = np.minimum(self.stop[live], self.arm_steps[live] - 1)
        err[t[None] >= until[:, None]] = 0.0
        if err.size:
            self.track[live] = np.maximum(self.track[live], err.max(axis=1))
        self.last_cup[live] = ref_cup[:, -1]
