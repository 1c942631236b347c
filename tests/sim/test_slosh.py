import mujoco
import numpy as np
import pytest
from scipy.special import jvp

from core.errors import InvalidParameter, ShapeMismatch
from core.sim.slosh import (
    KAPPA,
    XI,
    SloshParams,
    rest_state,
    sensor_voltage,
    simulate_slosh,
    slosh_pendulum_mjcf,
    wall_height,
)


def test_xi_is_the_first_zero_of_j1_derivative():
    assert abs(jvp(1, XI)) < 1e-4


def test_natural_frequency_of_small_swings_matches_the_formula():
    p = SloshParams(radius=0.04, fill_height=0.07, damping_ratio=0.0)
    omega = np.sqrt(p.gravity * XI / p.radius * np.tanh(XI * p.fill_height / p.radius))
    state = rest_state(1)
    state[0, :3] = [np.sin(0.01), 0.0, -np.cos(0.01)]
    dt = 1e-3
    tr = simulate_slosh(np.zeros((1, 4000, 3)), dt, p, state)
    x = tr.state[0, :, 0]
    up = np.flatnonzero((x[:-1] < 0) & (x[1:] >= 0))
    frac = -x[up] / (x[up + 1] - x[up])  # linear interpolation of the crossings
    period = np.mean(np.diff((up + frac) * dt))
    assert 2 * np.pi / period == pytest.approx(omega, rel=1e-3)
    assert p.length == pytest.approx(p.gravity / omega**2)


def test_damped_decay_rate_is_zeta_omega():
    p = SloshParams(damping_ratio=0.02)
    state = rest_state(1)
    state[0, :3] = [np.sin(0.01), 0.0, -np.cos(0.01)]
    dt = 1e-3
    tr = simulate_slosh(np.zeros((1, 3000, 3)), dt, p, state)
    x = tr.state[0, :, 0]
    peaks = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
    rate = -np.polyfit(peaks * dt, np.log(x[peaks]), 1)[0]
    assert rate == pytest.approx(p.damping_ratio * p.omega, rel=0.02)


def test_mass_ratio_formula_and_shallow_limit():
    p = SloshParams(radius=0.04, fill_height=0.09)
    r, h = p.radius, p.fill_height
    assert p.mass_ratio == pytest.approx(2 * r / (XI * (XI**2 - 1) * h) * np.tanh(XI * h / r))
    assert 0 < p.mass_ratio < 1


def test_numpy_pendulum_equals_mujoco_pendulum_with_the_same_gravity():
    p = SloshParams(damping_ratio=0.0)
    dt, n = 1e-3, 2500
    t = np.arange(n) * dt
    acc = np.stack([3 * np.sin(3 * t) * (t < 1.5), 2.5 * np.cos(5 * t) * (t < 2),
                    0.5 * np.sin(7 * t)], -1)[None]
    ours = simulate_slosh(acc, dt, p).state[0, :, :3]
    model = mujoco.MjModel.from_xml_string(slosh_pendulum_mjcf(p, dt))
    data = mujoco.MjData(model)
    bob = model.body("bob").id
    ref = [np.array([0.0, 0.0, -1.0])]
    for i in range(n):
        model.opt.gravity[:] = -acc[0, i] + np.array([0.0, 0.0, -p.gravity])
        mujoco.mj_step(model, data)
        mujoco.mj_kinematics(model, data)
        ref.append(data.xipos[bob] / p.length)
    ref = np.array(ref)
    assert np.max(np.abs(ref[:, :2])) > 0.3  # a swing far from linear
    np.testing.assert_allclose(ours, ref, atol=1e-5)


def test_at_rest_the_sensor_reads_zero_volts():
    p = SloshParams()
    tr = simulate_slosh(np.zeros((2, 500, 3)), 0.005, p)
    assert np.all(tr.voltage == 0.0)
    assert not tr.spilled(p).any()


def test_sensor_is_zero_below_the_ring_and_full_at_the_rim():
    p = SloshParams()
    d, w = p.freeboard, p.ring_width
    u = sensor_voltage(np.array([0.0, d - w, d - w / 2, d, d + 0.01]), p)
    np.testing.assert_allclose(u, [0.0, 0.0, p.u_max / 2, p.u_max, p.u_max])


def test_wall_height_is_kappa_r_sin_theta():
    p = SloshParams()
    th = 0.2
    s = rest_state(1)
    s[0, :3] = [0.0, np.sin(th), -np.cos(th)]
    assert wall_height(s, p)[0] == pytest.approx(KAPPA * p.radius * np.sin(th))
    assert KAPPA == pytest.approx(0.8368, abs=1e-4)


def _move(duration: float, stop: str, dt: float = 0.005, distance: float = 0.3) -> np.ndarray:
    """Cup accelerations of a straight 1-D move; smooth (min-jerk) or at constant speed."""
    t = np.arange(0.0, duration + 1.5, dt)
    u = np.clip(t / duration, 0, 1)
    if stop == "smooth":
        v = distance / duration * 30 * u**2 * (1 - u) ** 2
    else:
        v = np.where(t <= duration, distance / duration, 0.0)
    a = np.diff(v, prepend=0.0) / dt
    return np.stack([a, 0 * a, 0 * a], -1)[None]


def test_slow_smooth_motion_does_not_spill():
    p = SloshParams()
    tr = simulate_slosh(_move(4.0, "smooth"), 0.005, p)
    assert not tr.spilled(p)[0]
    assert tr.wall.max() < 0.5 * p.freeboard


def _ramp_then_stop(speed: float, dt: float = 0.005) -> np.ndarray:
    """Speed up gently (3 s, smoothstep) to ``speed``, cruise 1 s, stop dead, wait 1.5 s."""
    t = np.arange(0.0, 5.5, dt)
    u = np.clip(t / 3.0, 0, 1)
    v = np.where(t < 4.0, speed * u**2 * (3 - 2 * u), 0.0)
    a = np.diff(v, prepend=0.0) / dt
    return np.stack([a, 0 * a, 0 * a], -1)[None]


@pytest.mark.parametrize("factor", [0.6, 1.5])
def test_a_hard_stop_spills_above_the_linear_critical_speed(factor):
    p = SloshParams()
    # a stop at speed v starts a free swing of amplitude ~ v / (L omega) = v omega / g
    critical = p.gravity * np.sin(p.spill_angle) / p.omega
    tr = simulate_slosh(_ramp_then_stop(factor * critical), 0.005, p)
    assert tr.spilled(p)[0] == (factor > 1)


def test_bad_parameters_are_rejected():
    with pytest.raises(InvalidParameter, match="fill_height"):
        SloshParams(fill_height=0.2, cup_height=0.1)
    with pytest.raises(InvalidParameter, match="threshold"):
        SloshParams(threshold=10.0)
    with pytest.raises(ShapeMismatch):
        simulate_slosh(np.zeros((3, 2)), 0.01, SloshParams())
