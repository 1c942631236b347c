"""Recording folders made in the tests: a person's hand path as an upload would hold it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from core.io import Recording, load_recording, save_recording


def min_jerk(u: np.ndarray) -> np.ndarray:
    """Rest-to-rest time law on [0, 1]."""
    u = np.clip(u, 0.0, 1.0)
    return 10 * u**3 - 15 * u**4 + 6 * u**5


def carry_path(duration: float = 6.0, rest: float = 0.5, rate: float = 120.0,
               noise: float = 3e-4, size: float = 0.5, seed: int = 0
               ) -> tuple[np.ndarray, np.ndarray]:
    """A hand carrying something over ``size`` metres in a motion-capture frame of its own.

    Still for ``rest`` seconds at both ends, a lift and set-down on the way, sensor noise of
    ``noise`` metres; the frame's origin is far from the robot's (it must be moved).

    Returns:
        t (N,) [s] and positions (N, 3) [m].
    """
    t = np.arange(0.0, duration + 2 * rest, 1.0 / rate)
    s = min_jerk((t - rest) / duration)
    p = np.stack([1.5 + 0.2 * size * np.sin(np.pi * s), 2.0 + size * s,
                  0.9 + 0.15 * np.sin(np.pi * s)], axis=1)
    return t, p + np.random.default_rng(seed).normal(0.0, noise, p.shape)


def write_recording(root: Path, rec_id: str, t: np.ndarray, position: np.ndarray,
                    fps: float = 30.0, task: str = "liquid") -> Recording:
    """Save a trajectory-only recording under ``root`` (validated) and load it back."""
    rec = Recording(id=rec_id, task=task, source="uploaded", fps=fps,
                    frame_count=int(np.floor(t[-1] * fps)) + 1, t=t, position=position)
    return load_recording(save_recording(root, rec))
