"""The demonstration of one motion: tracked (30 Hz, noisy), retargeted, filtered, resampled.

q_d (T, 23) [rad] at the tracker's samples is the demonstrator's skeleton tracked with noise
(:func:`core.balance.demonstrate`), retargeted to the G1's joints and low-pass filtered. For the
servos it is interpolated to the control rate and preceded by a stand and a blend-in from the
stance.
"""

from __future__ import annotations

import numpy as np

from core.balance import Retargeter, demonstrate, smooth_joints
from core.experiments.humanoid.config import TrackerConfig
from core.sim.humanoid import Humanoid

__all__ = ["STAND", "BLEND", "demonstrated_joints", "upsample", "with_preroll"]

STAND, BLEND = 0.5, 1.0  # [s] standing still, then blending into the motion


def demonstrated_joints(h: Humanoid, motion: str, tracker: TrackerConfig,
                        rng: np.random.Generator) -> np.ndarray:
    """q_d (T, 23) [rad] of ``motion`` at the tracker's samples (tracked, retargeted, filtered)."""
    tracks = demonstrate(motion, rng, tracker.position_noise, tracker.angle_noise)
    return smooth_joints(Retargeter(h).joints(tracks), tracks.fps, tracker.filter_cutoff)


def upsample(q: np.ndarray, up: int) -> np.ndarray:
    """Linear interpolation of q (T, J) to ``up`` times the rate: ((T - 1) up + 1, J)."""
    t_in = np.arange(len(q)) * up
    t_out = np.arange((len(q) - 1) * up + 1)
    return np.stack([np.interp(t_out, t_in, q[:, j]) for j in range(q.shape[1])], axis=1)


def with_preroll(q0: np.ndarray, motion: np.ndarray, rate: float) -> np.ndarray:
    """``STAND`` s at q0 (23,), a ``BLEND`` s raised-cosine blend, then the motion (T_c, 23)."""
    n_stand, n_blend = round(STAND * rate), round(BLEND * rate)
    w = 0.5 * (1.0 - np.cos(np.pi * np.arange(n_blend) / n_blend))
    return np.vstack([np.tile(q0, (n_stand, 1)), q0 + w[:, None] * (motion[0] - q0), motion])
