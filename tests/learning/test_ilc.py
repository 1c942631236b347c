"""ILC, Eq. (68), and the phase-domain speed ILC, Eqs. (70)-(72)."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.learning import ilc_update, phase_step, speed_ilc_update


def _plant(u: np.ndarray, a: float, b: float) -> np.ndarray:
    """y(k + 1) = a y(k) + b u(k), y(0) = 0: output samples y(1..T) for inputs u(0..T-1)."""
    y, out = 0.0, np.empty_like(u)
    for k, uk in enumerate(u):
        y = a * y + b * uk
        out[k] = y
    return out


def _learn(eta: float, iterations: int) -> np.ndarray:
    """Run ILC on the plant; e(k + 1) is aligned with u(k) by the plant's one-step delay."""
    a, b = 0.5, 1.0
    ref = np.sin(np.linspace(0, np.pi, 30))
    u = np.zeros(30)
    errors = []
    for _ in range(iterations):
        e = ref - _plant(u, a, b)  # e[k] is the error at sample k + 1, caused by u(0..k)
        errors.append(np.max(np.abs(e)))
        u = ilc_update(u, e, kappa=1.0, eta=eta, lead=0)
    return np.array(errors)


def test_ilc_converges_when_the_gain_is_within_the_bound():
    # |1 - eta b| < 1 with the first Markov parameter b = 1: convergence for eta in (0, 2)
    errors = _learn(eta=0.5, iterations=200)
    assert errors[-1] < 1e-8 * errors[0]


def test_ilc_diverges_beyond_the_gain_bound():
    errors = _learn(eta=2.5, iterations=60)
    assert errors[-1] > 1e3 * errors[0]


def test_lead_reads_the_error_ahead_and_holds_the_last_sample():
    u = np.zeros(4)
    e = np.array([1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(ilc_update(u, e, kappa=1.0, eta=1.0, lead=1), [2, 3, 4, 4])
    np.testing.assert_array_equal(ilc_update(u + 1, e * 0, kappa=0.5, eta=1.0), 0.5)


def test_speed_ilc_reads_the_error_one_prediction_step_ahead():
    tau, alpha_x, dt = 2.0, 3.0, 0.05
    x = np.exp(-alpha_x * np.linspace(0, 1, 40))
    nu = 1.0 + 0.2 * x
    e = 0.7 * x - 0.1  # linear in phase: interpolation is exact inside the samples
    new = speed_ilc_update(x, nu, e, alpha_x, tau, dt, kappa=1.0, eta=0.4)
    x_ahead = x - alpha_x * nu * x / tau * dt
    inside = x_ahead >= x.min()
    np.testing.assert_allclose(new[inside], nu[inside] + 0.4 * (0.7 * x_ahead[inside] - 0.1))
    np.testing.assert_allclose(phase_step(x, nu, alpha_x, tau, dt), x_ahead - x)


def test_speed_ilc_without_error_keeps_nu():
    x = np.linspace(1.0, 0.01, 20)
    nu = np.linspace(1.0, 2.0, 20)
    np.testing.assert_allclose(speed_ilc_update(x, nu, np.zeros(20), 2.0, 1.0, 0.1), nu)


def test_bad_inputs_are_rejected():
    with pytest.raises(ShapeMismatch):
        ilc_update(np.zeros(3), np.zeros(4))
    with pytest.raises(InvalidParameter, match="lead"):
        ilc_update(np.zeros(3), np.zeros(3), lead=-1)
    with pytest.raises(InvalidData, match="monotonic"):
        speed_ilc_update(np.array([1.0, 0.5, 0.7]), np.ones(3), np.zeros(3), 1.0, 1.0, 0.1)
