"""The two whole-body rows of the policy: a CoG preview shift and a balanced feed-forward.

The CoG preview shift (J_a^+'s CoG columns, feet kept) works against the initial rollout's
measured CoP error. The balanced feed-forward adds the initial rollout's servo error
q_r - q_exec to the waist and arm commands (one step of iterative learning control; not the
legs, whose servo error is the torque that carries the body), together with the CoG shift that
cancels the CoP error it adds. Each CoG shift mixes the pendulum inverse of the error and its
90-degree lead by least squares on the measured CoP responses of two small probe rollouts
(:func:`cog_shifts`, :func:`cancelling`).
"""

from __future__ import annotations

import numpy as np

from core.balance import GRAVITY, Rollout, pendulum_inverse
from core.experiments.humanoid.measures import cop_error
from core.experiments.humanoid.plant import rollout
from core.experiments.humanoid.policy import Policy, group_masks
from core.experiments.humanoid.scene import MotionScene

__all__ = ["PROBE", "Prober", "cog_shifts", "feedforward", "cancelling", "whole_body_rows"]

PROBE = 0.1  # theta of the probes that measure the CoP response of the CoG shifts


def cog_shifts(scene: MotionScene, error: np.ndarray, shift: np.ndarray, height: float
               ) -> np.ndarray:
    """Joint changes (2, T_c, 23) [rad] moving the CoG against a CoP error (T_c, 2) [m].

    The CoP error e(t) of an executed rollout (Eq. (67)) is turned into a CoG shift by
    inverting the pendulum (55)-(57) over the whole motion
    (:func:`~core.balance.zmp.pendulum_inverse`, T^2 = z_CoG / g, ``height`` = z_CoG [m]):
    dc - T^2 dc'' = -e would cancel e if the robot were that pendulum (a preview of the known
    motion, as in Kajita's ZMP preview control, ref. [95] of Section 3.1). The servos and the
    stance make the robot a lightly damped oscillator instead (ankle servos against the body's
    inertia and gravity: about 1 Hz on the G1, where the waving excites it) whose phase lag the
    pendulum does not know, so two shifts are returned, dc and T d(dc)/dt (90 degrees ahead),
    and PoWER learns their mix. Each is mapped to the joints by the controller's J_a^+ (CoG
    columns, ``shift`` (T_c, 23, 2) [rad / m]), so the feet keep their relative pose.
    """
    period = float(np.sqrt(height / GRAVITY))
    dc = -pendulum_inverse(error, period, scene.rate)
    lead = period * np.gradient(dc, 1.0 / scene.rate, axis=0)
    return np.stack([np.einsum("tjk,tk->tj", shift, u) for u in (dc, lead)])


def feedforward(scene: MotionScene, policy: Policy, balanced: np.ndarray, played: Rollout
                ) -> np.ndarray:
    """Servo feed-forward (23, N): the rollout's q_r - q_exec added to the command (waist, arms).

    One step of iterative learning control: the servos lag and sag, so the robot executes less
    than it is told. Not for the legs: a stance leg's servo error is the torque that carries the
    body, and "compensating" it moves the base and the CoP, not the limb.
    """
    motion = balanced[scene.start:]
    executed = motion.copy()
    done = len(played.t) - scene.start
    if done > 0:
        executed[:done] = played.q[scene.start:]
    legs = group_masks()[0]
    return policy.fit_change(motion - executed) * ~legs


class Prober:
    """Plays probe commands (no learning trials) and measures their CoP errors (T_c, 2) [m].

    Args:
        scene: the motion's scene.
        policy: the policy whose balanced weights the probes change.
        preroll: (start, 23) [rad] references before the motion.
    """

    def __init__(self, scene: MotionScene, policy: Policy, preroll: np.ndarray) -> None:
        self.scene, self.policy, self.preroll = scene, policy, preroll

    def error(self, weights_change: np.ndarray) -> tuple[np.ndarray, Rollout]:
        """CoP error (T_c, 2) [m] and rollout of the balanced weights plus ``weights_change``."""
        p = self.policy
        motion = p.position_offset + p.position_matrix @ (p.balanced_weights
                                                          + weights_change).T
        ref = np.vstack([self.preroll, motion])
        played = rollout(self.scene, ref)
        return cop_error(self.scene, played, len(ref)), played


def cancelling(scene: MotionScene, prober: Prober, base: np.ndarray, target: np.ndarray,
               shifts: np.ndarray, policy: Policy) -> np.ndarray:
    """The mix of the two CoG shifts (2, T_c, 23) that best cancels ``target`` (T_c, 2) [m].

    The CoP responses of the two shifts are measured (probes of size :data:`PROBE`, linear for
    such small shifts, from the commands ``base`` (23, N) change) and the mix is their least
    squares against -target on the motion's samples. The robot's phase lag is thus measured,
    not modelled. Returns the mixed weight change (23, N).
    """
    reference, _ = prober.error(base)
    rows = [policy.fit_change(dq[scene.start:]) for dq in shifts]
    responses = [(prober.error(base + PROBE * row)[0] - reference) / PROBE for row in rows]
    cut = slice(scene.start, None)
    a = np.stack([r[cut].ravel() for r in responses], axis=1)
    mix = np.linalg.lstsq(a, -target[cut].ravel(), rcond=None)[0]
    return mix[0] * rows[0] + mix[1] * rows[1]


def whole_body_rows(scene: MotionScene, policy: Policy, balanced: np.ndarray, shift: np.ndarray,
                    preroll: np.ndarray, initial: Rollout) -> np.ndarray:
    """The whole-body rows (2, 23, N): balanced feed-forward, then the CoG preview shift.

    The CoG shift cancels the initial rollout's CoP error; the feed-forward comes with the
    CoG shift that cancels the CoP error it adds (arms executed as demonstrated excite the
    stance more than lagging ones), so neither row trades fidelity for balance to first order.
    Both mixes are measured on probe rollouts (:func:`cancelling`).
    """
    prober = Prober(scene, policy, preroll)
    height = float(np.mean(initial.com[:, 2]))
    e0 = cop_error(scene, initial, len(shift))
    cog = cancelling(scene, prober, np.zeros_like(policy.balanced_weights), e0,
                     cog_shifts(scene, e0, shift, height), policy)
    forward = feedforward(scene, policy, balanced, initial)
    added = prober.error(forward)[0] - e0
    forward = forward + cancelling(scene, prober, forward, added,
                                   cog_shifts(scene, added, shift, height), policy)
    return np.array([forward, cog])
