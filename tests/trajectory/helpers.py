"""Shared demonstrations for the trajectory tests."""

import numpy as np


def min_jerk(u: np.ndarray) -> np.ndarray:
    return 10 * u**3 - 15 * u**4 + 6 * u**5


def demo_time(n: int = 500, tau: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
    """A 3-DOF rest-to-rest demonstration, each DOF with its own shape."""
    t = np.linspace(0.0, tau, n)
    s = min_jerk(t / tau)
    y = np.stack([s + 0.3 * np.sin(2 * np.pi * s), -0.5 * s**2, 0.2 * np.sin(3 * np.pi * s)], 1)
    return t, y


def demo_path(n: int = 800, tau: float = 2.0, law=min_jerk, curve: int = 0):
    """A 3-D geometric path travelled with the time law ``law`` (rest to rest)."""
    t = np.linspace(0.0, tau, n)
    s = law(t / tau)
    if curve == 0:
        y = np.stack([np.cos(2 * s), np.sin(3 * s), 0.5 * s], 1)
    else:
        y = np.stack([0.8 * s, 0.3 * np.sin(4 * s), 0.2 * np.cos(2 * s)], 1)
    return t, y
