import json

import numpy as np
import pytest
from scipy.spatial import cKDTree

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.trajectory import ALDMP, arc_length
from tests.trajectory.helpers import demo_path, min_jerk


def slow_fast(u):
    """A rest-to-rest time law unlike min-jerk: slow first half, fast second half."""
    return min_jerk(u + 0.15 * np.sin(2 * np.pi * u) / np.pi)


@pytest.fixture(scope="module")
def demo():
    return demo_path()


@pytest.fixture(scope="module")
def model(demo):
    return ALDMP.fit(*demo, n_basis=40)


def polyline_distance(points, curve):
    """Distance of each point to the polyline ``curve`` (segments beside the nearest vertex)."""
    _, i = cKDTree(curve).query(points)
    best = np.full(len(points), np.inf)
    for j0 in (i - 1, i):
        j0 = np.clip(j0, 0, len(curve) - 2)
        a, b = curve[j0], curve[j0 + 1]
        s = np.clip(np.sum((points - a) * (b - a), 1) / np.sum((b - a) ** 2, 1), 0, 1)
        best = np.minimum(best, np.linalg.norm(points - a - s[:, None] * (b - a), axis=1))
    return best


def test_arc_length_of_a_straight_line():
    t = np.linspace(0, 1, 201)
    y = np.outer(t**2, [3.0, 4.0])
    speed, sigma, length = arc_length(t, y)
    assert np.isclose(length, 5.0, rtol=1e-4)
    np.testing.assert_allclose(sigma, t**2, atol=1e-4)


def test_reproduces_the_demonstrated_path(demo, model):
    t, y = demo
    _, sigma, length = arc_length(t, y)
    path = model.path(2001)[0]
    ref = np.stack([np.interp(np.linspace(0, 1, 2001), sigma, y[:, j]) for j in range(3)], 1)
    # 40 basis functions along a smooth path: the sigma-weighted fit is accurate to ~1e-5;
    # linear interpolation of the demo itself is good to ~1e-6 of the length here.
    assert np.abs(path - ref).max() < 1e-4 * length


def test_reproduces_the_demonstration_in_time(demo, model):
    t, y = demo
    r = model.rollout(t[1] - t[0])
    # the timing comes from the 1-D fit (46) of sigma_dot, which cannot follow its
    # sigma^(2/3) growth from rest exactly: a few percent
    assert abs(r.duration[0] - t[-1]) < 0.05 * t[-1]
    n = min(len(t), r.position.shape[1])
    rmse = np.sqrt(np.mean((r.position[0, :n] - y[:n]) ** 2))
    assert rmse < 0.03 * np.ptp(y)
    assert np.abs(r.position[0, 0] - y[0]).max() < 1e-12
    assert np.abs(r.velocity[0, 0]).max() < 0.05 * np.abs(np.gradient(y, t, axis=0)).max()


def test_random_speed_weights_do_not_move_the_path(demo, model):
    t, y = demo
    _, _, length = arc_length(t, y)
    rng = np.random.default_rng(0)
    v = model.speed_weights + rng.normal(0, 0.5, size=(6, model.speed_basis.n))
    r = model.rollout(0.005, speed_weights=v)
    dense = model.rollout(0.0002).position[0]  # same sigma grid, densely sampled
    for k in range(6):
        upto = r.t <= r.duration[k]
        pts = r.position[k, upto]
        assert polyline_distance(pts, dense).max() < 1e-7 * length
        assert polyline_distance(pts, y).max() < 1e-4 * length


def test_speed_transfer_from_a_donor(demo, model):
    t_b, y_b = demo_path(n=700, tau=3.0, law=slow_fast, curve=1)
    donor = ALDMP.fit(t_b, y_b, n_basis=40)
    moved = model.with_speed_weights(donor.speed_weights, donor.speed_floor)
    r = moved.rollout(0.005)
    d_own = donor.rollout(0.005)
    assert abs(r.duration[0] - d_own.duration[0]) < 1e-3 * d_own.duration[0]
    assert abs(r.duration[0] - t_b[-1]) < 0.005 * t_b[-1]  # the donor's duration, kept
    # speed profile sigma_dot(t) of the donor's demonstration on the recipient's path
    speed_b, _, length_b = arc_length(t_b, y_b)
    upto = r.t <= min(r.duration[0], t_b[-1])
    sd_rec = np.linalg.norm(r.velocity[0, upto], axis=1) / model.length
    sd_don = np.interp(r.t[upto], t_b, speed_b / length_b)
    assert np.sqrt(np.mean((sd_rec - sd_don) ** 2)) < 0.05 * sd_don.max()
    # densely sampled a little past sigma = 1, so the path's very end is on it too
    dense = model.rollout(0.0002, float(model.durations()[0]) + 0.01).position[0]
    assert polyline_distance(r.position[0, upto], dense).max() < 1e-7 * model.length


def test_no_blow_up_with_rest_at_start_and_end():
    t, y = demo_path(n=600, tau=2.0)
    pad = 50
    dt = t[1] - t[0]
    tt = np.arange(len(t) + 2 * pad) * dt
    yy = np.concatenate([np.repeat(y[:1], pad, 0), y, np.repeat(y[-1:], pad, 0)])
    m = ALDMP.fit(tt, yy, n_basis=30)
    assert np.all(np.isfinite(m.weights)) and np.all(np.isfinite(m.speed_weights))
    r = m.rollout(dt)
    assert np.all(np.isfinite(r.position)) and np.all(np.isfinite(r.acceleration))
    assert abs(r.duration[0] - t[-1]) < 0.06 * t[-1]  # the moving part: rest is trimmed
    assert np.abs(r.position[0, -1] - y[-1]).max() < 1e-3 * m.length


def test_stop_in_the_middle_is_rejected():
    t, y = demo_path(n=400)
    y = np.concatenate([y[:200], np.repeat(y[199:200], 30, 0), y[200:]])
    t = np.linspace(0, 2.2, len(y))
    with pytest.raises(InvalidData, match="stops in the middle"):
        ALDMP.fit(t, y, n_basis=20)


def test_zero_length_path_is_rejected():
    with pytest.raises(InvalidData, match="zero length"):
        ALDMP.fit(np.linspace(0, 1, 50), np.ones((50, 3)), n_basis=5)


def test_bad_input_is_rejected(demo):
    t, y = demo
    with pytest.raises(InvalidData, match="finite"):
        ALDMP.fit(t, np.where(np.arange(len(t))[:, None] == 5, np.inf, y))
    with pytest.raises(ShapeMismatch):
        ALDMP.fit(t[:-2], y)
    with pytest.raises(InvalidParameter, match="basis count"):
        ALDMP.fit(t, y, n_basis=0)
    with pytest.raises(InvalidData, match="strictly increasing"):
        ALDMP.fit(t[::-1], y)


def test_batched_equals_single(model):
    rng = np.random.default_rng(4)
    v = model.speed_weights + rng.normal(0, 0.3, size=(4, model.speed_basis.n))
    w = model.weights + rng.normal(0, 5, size=(4, *model.weights.shape))
    batch = model.rollout(0.005, 3.0, weights=w, speed_weights=v)
    for k in range(4):
        one = model.rollout(0.005, 3.0, weights=w[k], speed_weights=v[k])
        for a, b in ((batch.position, one.position), (batch.velocity, one.velocity),
                     (batch.acceleration, one.acceleration), (batch.progress, one.progress)):
            assert np.abs(a[k] - b[0]).max() <= 1e-12 * max(1.0, np.abs(b).max())
        assert batch.duration[k] == pytest.approx(one.duration[0], rel=1e-14)


def test_linear_map_equals_rollout(model):
    rng = np.random.default_rng(5)
    w = model.weights + rng.normal(0, 5, size=(2, *model.weights.shape))
    lin = model.linear_map(0.005)
    r = model.rollout(0.005, lin.t[-1], weights=w)
    for a, b in zip(lin.apply(w), (r.position, r.velocity, r.acceleration), strict=True):
        np.testing.assert_allclose(a, b, atol=1e-9 * np.abs(b).max())


def test_online_steps_follow_the_rollout(model):
    # a fine sigma grid: the fitted sigma_dot rises steeply from its slow start (the time the
    # demonstration spends there), where Simpson on the default 1000 steps is off by ~1e-4
    r = model.rollout(0.002, path_steps=8000)
    s = model.initial_state()
    for _ in range(1, 300):
        s = model.step(s, 0.002)
    assert np.abs(s.position - r.position[0, 299]).max() < 1e-5 * model.length


def test_dict_round_trip_gives_identical_rollouts(model):
    m2 = ALDMP.from_dict(json.loads(json.dumps(model.to_dict())))
    a, b = model.rollout(0.01), m2.rollout(0.01)
    np.testing.assert_array_equal(a.position, b.position)
    np.testing.assert_array_equal(a.duration, b.duration)


def _via_point_path(seed: int, n: int = 900, tau: float = 2.5):
    """A smooth 3-D path through 5 random via points, travelled from rest to rest (min-jerk)."""
    from scipy.interpolate import CubicSpline

    rng = np.random.default_rng(seed)
    via = np.cumsum(rng.normal(0.0, 0.3, size=(5, 3)), axis=0)
    t = np.linspace(0.0, tau, n)
    return t, CubicSpline(np.linspace(0.0, 1.0, 5), via)(min_jerk(t / tau))


def _uneven(t, y, seed: int):
    """The same motion sampled at uneven times (jittered clock), interpolated."""
    rng = np.random.default_rng(seed)
    steps = np.diff(t).mean() * rng.uniform(0.5, 1.5, size=len(t) - 1)
    tu = np.concatenate([[0.0], np.cumsum(steps)]) * t[-1] / steps.sum()
    return tu, np.stack([np.interp(tu, t, y[:, j]) for j in range(y.shape[1])], 1)


DURATION_PATHS = {
    "min-jerk curve": lambda: demo_path(),
    "slow-fast law, other curve": lambda: demo_path(n=700, tau=3.0, law=slow_fast, curve=1),
    "via points, seed 11": lambda: _via_point_path(11),
    "via points, seed 12, 4 s": lambda: _via_point_path(12, n=400, tau=4.0),
    "uneven sampling": lambda: _uneven(*_via_point_path(13), seed=14),
    "sensor noise 0.2 mm": lambda: (lambda t, y: (t, y + np.random.default_rng(15).normal(
        0.0, 2e-4, size=y.shape)))(*_via_point_path(16, n=500, tau=5.0)),
}


@pytest.mark.parametrize("name", list(DURATION_PATHS))
@pytest.mark.parametrize("n_basis", [20, 50])
def test_the_reproduction_takes_the_demonstrations_duration(name, n_basis):
    t, y = DURATION_PATHS[name]()
    m = ALDMP.fit(t, y, n_basis=n_basis)
    r = m.rollout(0.002)  # the time-domain integration (51)-(53) on its default sigma grid
    assert abs(r.duration[0] - t[-1]) < 0.005 * t[-1]
    assert abs(m.durations(path_steps=20_000)[0] - t[-1]) < 1e-5 * t[-1]  # the exact integral


@pytest.mark.parametrize("name", ["min-jerk curve", "via points, seed 11"])
def test_the_plain_least_squares_of_eq_46_comes_out_short_from_rest(name):
    # the cause: sigma_dot rises like sigma^(2/3) from rest; the smooth fit is too fast there
    t, y = DURATION_PATHS[name]()
    plain = ALDMP.fit(t, y, n_basis=40, match_duration=False)
    matched = ALDMP.fit(t, y, n_basis=40)
    assert plain.durations()[0] < 0.99 * t[-1]
    _, sigma, _ = arc_length(t, y)
    start = sigma < 1e-3  # the first thousandth of the path
    x = np.exp(-plain.gains.alpha_x * sigma[start])
    assert np.all(plain.sigma_dot(x) > np.gradient(sigma, t)[start])
    # the constrained fit stays as close to the samples as the plain one (within 5 %)
    speed, _, length = arc_length(t, y)
    xs = np.exp(-plain.gains.alpha_x * sigma)
    rms = [np.sqrt(np.mean((m.sigma_dot(xs) - speed / length) ** 2)) for m in (plain, matched)]
    assert rms[1] < 1.05 * rms[0]
