import json

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.trajectory import DMP, discretize, lti_scan
from core.trajectory.discretization import Gains, system_matrix
from core.trajectory.integration import simulate
from core.trajectory.regression import central_differences, solve_normal_equations
from tests.trajectory.helpers import demo_time


@pytest.fixture(scope="module")
def demo():
    return demo_time()


@pytest.fixture(scope="module")
def dmp(demo):
    return DMP.fit(*demo, n_basis=30)


def reference(d: DMP, t_eval, v=None, y0=None):
    """DOP853 on Eq. (26)-(28) with the phase integrated too (no closed form, no hold)."""
    g, az, bz, ax = d.goal, d.gains.alpha_z, d.gains.beta_z, d.gains.alpha_x
    v = d.speed_weights if v is None else v
    nd = d.start.size

    def rhs(_, s):
        y, z, x = s[:nd], s[nd:2 * nd], s[-1]
        nu = 1.0 + d.speed_basis.normalized(np.array([x]))[0] @ v
        f = d.forcing(np.array([x]))[0]
        return np.concatenate([nu * z, nu * (az * (bz * (g - y) - z) + f), [-nu * ax * x]]) / d.tau

    s0 = np.concatenate([d.start if y0 is None else y0, np.zeros(nd), [1.0]])
    sol = solve_ivp(rhs, (0, t_eval[-1]), s0, method="DOP853", t_eval=t_eval, rtol=1e-12,
                    atol=1e-12)
    return sol.y[:nd].T


def test_foh_step_is_exact_for_a_linear_input():
    gains, tau, h = Gains(), 0.7, 0.01
    phi, g0, g1 = discretize(gains, tau, h)
    a = system_matrix(gains, tau)
    f0, f1, s0 = 2.0, -3.0, np.array([0.3, -0.2])
    sol = solve_ivp(lambda t, s: a @ s + np.array([0, 1 / tau]) * (f0 + (f1 - f0) * t / h),
                    (0, h), s0, rtol=1e-13, atol=1e-14, method="DOP853")
    np.testing.assert_allclose(phi @ s0 + g0 * f0 + g1 * f1, sol.y[:, -1], atol=1e-12)


def test_scan_equals_sequential_recurrence():
    rng = np.random.default_rng(0)
    phi = discretize(Gains(), 1.0, 0.01)[0]
    e = rng.normal(size=(2, 777, 5))
    s = np.empty_like(e)
    s[:, 0] = e[:, 0]
    for n in range(1, e.shape[1]):
        s[:, n] = phi @ s[:, n - 1] + e[:, n]
    np.testing.assert_allclose(lti_scan(phi, e), s, atol=1e-12)


def test_reproduces_demonstration(demo, dmp):
    t, y = demo
    r = dmp.rollout(t[1] - t[0], t[-1])
    rmse = np.sqrt(np.mean((r.position[0] - y) ** 2))
    # 30 basis functions on a smooth 1.5 s movement: the forcing target is smooth, its
    # least-squares residual tiny; 1e-3 of the range is the bench's target.
    assert rmse < 1e-3 * np.ptp(y)


def test_integration_matches_dop853_with_second_order_error(dmp):
    errs = []
    for dt in (0.01, 0.005):
        r = dmp.rollout(dt, dmp.tau)
        errs.append(np.abs(r.position[0] - reference(dmp, r.t)).max())
    assert errs[1] < 1e-4
    assert errs[0] / errs[1] > 3.0  # first-order hold: O(dt^2)


def test_converges_to_goal_and_to_a_changed_goal(dmp):
    for g in (dmp.goal, dmp.goal + np.array([0.5, -0.3, 0.2])):
        r = dmp.with_goal(g).rollout(0.005, 4 * dmp.tau)
        assert np.abs(r.position[0, -1] - g).max() < 1e-4
        assert np.abs(r.velocity[0, -1]).max() < 1e-3


def test_changed_start_and_tau_match_reference(dmp):
    d = dmp.with_start(dmp.start + 0.2).with_tau(2.0 * dmp.tau)
    r = d.rollout(0.005)
    assert np.isclose(r.t[-1], d.tau)
    np.testing.assert_allclose(r.position[0], reference(d, r.t), atol=1e-4)


def test_velocity_and_acceleration_are_derivatives_of_position(dmp):
    r = dmp.rollout(0.001)
    dt = 0.001
    np.testing.assert_allclose(np.gradient(r.position[0], dt, axis=0)[1:-1], r.velocity[0, 1:-1],
                               atol=1e-3 * np.abs(r.velocity).max())
    np.testing.assert_allclose(np.gradient(r.velocity[0], dt, axis=0)[1:-1],
                               r.acceleration[0, 1:-1], atol=1e-3 * np.abs(r.acceleration).max())


def test_zero_speed_weights_equal_plain_dmp(dmp):
    plain = dmp.rollout(0.002)
    scaled = dmp.rollout(0.002, speed_weights=np.zeros(dmp.speed_basis.n))
    for a, b in ((plain.position, scaled.position), (plain.velocity, scaled.velocity),
                 (plain.acceleration, scaled.acceleration)):
        assert np.abs(a - b).max() <= 1e-12 * max(1.0, np.abs(a).max())


@pytest.mark.parametrize("k", [2.0, 0.5])
def test_constant_nu_is_the_same_path_k_times_faster(dmp, k):
    dt = 0.002
    n = dmp.speed_basis.n
    fast = dmp.rollout(dt, dmp.tau / k, speed_weights=np.full(n, k - 1), path_step=k * dt)
    plain = dmp.rollout(k * dt, dmp.tau)
    np.testing.assert_allclose(fast.position, plain.position, atol=1e-10)
    np.testing.assert_allclose(fast.velocity, k * plain.velocity, atol=1e-9)
    np.testing.assert_allclose(fast.acceleration, k**2 * plain.acceleration, atol=1e-7)
    np.testing.assert_allclose(fast.duration, dmp.tau / k, rtol=1e-12)


def test_random_nu_matches_dop853_and_keeps_the_path(dmp):
    rng = np.random.default_rng(3)
    v = rng.uniform(-0.5, 1.0, dmp.speed_basis.n)
    r = dmp.rollout(0.002, 2 * dmp.tau, speed_weights=v)
    np.testing.assert_allclose(r.position[0], reference(dmp, r.t, v), atol=1e-4)
    plain = dmp.rollout(0.0005, 3 * dmp.tau).position[0]
    dist = np.min(np.linalg.norm(r.position[0][:, None] - plain[None], axis=2), axis=1)
    assert dist.max() < 2e-3 * np.ptp(plain)  # vertex spacing of the dense plain path


def test_perturbation_recovers_to_goal(dmp):
    dt, state = 0.005, dmp.initial_state()
    r = dmp.rollout(dt)
    for n in range(1, 100):
        state = dmp.step(state, dt)
        assert np.abs(state.position - r.position[0, n]).max() < 1e-10
    kicked = type(state)(state.position + 0.3, state.velocity - 1.0, state.progress, state.time)
    state = kicked
    while state.time < 4 * dmp.tau:
        state = dmp.step(state, dt)
    assert np.abs(state.position - dmp.goal).max() < 1e-3


def test_batched_equals_single(dmp):
    rng = np.random.default_rng(1)
    w = dmp.weights + rng.normal(0, 50, size=(5, *dmp.weights.shape))
    v = rng.uniform(-0.3, 0.3, size=(5, dmp.speed_basis.n))
    for vv in (None, v):
        batch = dmp.rollout(0.004, weights=w, speed_weights=vv)
        for k in range(5):
            one = dmp.rollout(0.004, weights=w[k], speed_weights=None if vv is None else vv[k])
            for a, b in ((batch.position, one.position), (batch.velocity, one.velocity),
                         (batch.acceleration, one.acceleration)):
                assert np.abs(a[k] - b[0]).max() <= 1e-12 * max(1.0, np.abs(b).max())


@pytest.mark.parametrize("with_nu", [False, True])
def test_linear_map_equals_rollout(dmp, with_nu):
    rng = np.random.default_rng(2)
    v = rng.uniform(-0.3, 0.3, dmp.speed_basis.n) if with_nu else None
    w = dmp.weights + rng.normal(0, 30, size=(3, *dmp.weights.shape))
    lin = dmp.linear_map(0.004, speed_weights=v)
    r = dmp.rollout(0.004, weights=w, speed_weights=v)
    for a, b in zip(lin.apply(w), (r.position, r.velocity, r.acceleration), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-9 * np.abs(b).max())


def test_dict_round_trip_gives_identical_rollouts(dmp):
    d = dmp.with_speed_weights(np.linspace(-0.2, 0.4, dmp.speed_basis.n))
    d2 = DMP.from_dict(json.loads(json.dumps(d.to_dict())))
    np.testing.assert_array_equal(d.rollout(0.01).position, d2.rollout(0.01).position)


def test_features_reproduce_forcing(dmp):
    t = np.linspace(0, dmp.tau, 20)
    np.testing.assert_allclose(dmp.features(t) @ dmp.weights.T, dmp.forcing(dmp.phase(t)))
    np.testing.assert_allclose(dmp.activations(t) * dmp.phase(t)[:, None], dmp.features(t))


def test_ridge_shrinks_weights(demo):
    w0 = DMP.fit(*demo, n_basis=20).weights
    w1 = DMP.fit(*demo, n_basis=20, ridge=1e3).weights
    assert np.linalg.norm(w1) < np.linalg.norm(w0)


def test_bad_input_is_rejected(demo):
    t, y = demo
    bad = y.copy()
    bad[3, 1] = np.nan
    with pytest.raises(InvalidData, match="finite"):
        DMP.fit(t, bad)
    with pytest.raises(InvalidData, match="at least"):
        DMP.fit(t[:10], y[:10], n_basis=20)
    t2 = t.copy()
    t2[5] = t2[4]
    with pytest.raises(InvalidData, match="strictly increasing"):
        DMP.fit(t2, y)
    with pytest.raises(ShapeMismatch):
        DMP.fit(t, y[:-1])
    with pytest.raises(InvalidParameter, match="basis count"):
        DMP.fit(t, y, n_basis=0)
    d = DMP.fit(t, y, n_basis=10)
    with pytest.raises(ShapeMismatch):
        d.rollout(0.01, weights=np.zeros((2, 3, 11)))
    with pytest.raises(InvalidParameter, match="> 0"):
        d.rollout(0.01, speed_weights=np.full(10, -2.0))
    with pytest.raises(InvalidParameter, match="dt"):
        d.rollout(-0.01)
    with pytest.raises(InvalidData, match="keys|missing"):
        DMP.from_dict({**d.to_dict(), "extra": 1})


def test_central_differences_equal_numpy_gradient():
    rng = np.random.default_rng(7)
    s = np.cumsum(rng.uniform(0.01, 1.0, 300))
    y = rng.normal(size=(300, 4))
    np.testing.assert_allclose(central_differences(s, y), np.gradient(y, s, axis=0, edge_order=2),
                               rtol=1e-10, atol=1e-10 * np.abs(y).max() / np.diff(s).min())


def test_cholesky_normal_equations_equal_lstsq(demo):
    t, y = demo
    d = DMP.fit(t, y, n_basis=25)
    f = d.features(t - t[0])
    target = f @ d.weights.T + np.random.default_rng(0).normal(0, 1, size=y.shape)
    w = solve_normal_equations(f.T @ f, f.T @ target)
    ref = np.linalg.lstsq(f, target, rcond=None)[0].T
    np.testing.assert_allclose(w, ref, rtol=1e-8, atol=1e-8 * np.abs(ref).max())


def test_fit_equals_dense_least_squares(demo):
    t, y = demo
    d = DMP.fit(t, y, n_basis=30)
    s = t - t[0]
    yd = np.gradient(y, s, axis=0, edge_order=2)
    ydd = np.gradient(yd, s, axis=0, edge_order=2)
    g, az, bz = y[-1], d.gains.alpha_z, d.gains.beta_z
    target = d.tau**2 * ydd + az * d.tau * yd - az * bz * (g - y)
    ref = np.linalg.lstsq(d.features(s), target, rcond=None)[0].T
    np.testing.assert_allclose(d.weights, ref, rtol=1e-7, atol=1e-7 * np.abs(ref).max())


def test_batch_with_a_start_velocity_per_rollout_equals_single(dmp):
    rng = np.random.default_rng(8)
    w = dmp.weights + rng.normal(0, 20, size=(3, *dmp.weights.shape))
    z0 = rng.normal(0, 1, size=(3, dmp.start.size))
    batch = simulate(dmp._system(), w, z0, 0.01, 151, None, None)
    for k in range(3):
        one = simulate(dmp._system(), w[k:k + 1], z0[k:k + 1], 0.01, 151, None, None)
        for a, b in ((batch.position, one.position), (batch.velocity, one.velocity),
                     (batch.acceleration, one.acceleration)):
            assert np.abs(a[k] - b[0]).max() <= 1e-12 * max(1.0, np.abs(b).max())
