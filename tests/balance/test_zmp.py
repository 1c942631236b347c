import numpy as np
import pytest

from core.balance.zmp import (
    GRAVITY,
    center_of_pressure,
    distance_outside,
    inside_polygon,
    pendulum_inverse,
    pendulum_zmp,
    polygon_center,
    polygon_radius,
    project_to_polygon,
    support_polygon,
)
from core.errors import InvalidData, InvalidParameter, ShapeMismatch

SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_pendulum_zmp_matches_a_hand_computed_case():
    # CoG at 0.8 m, accelerating 0.5 m/s^2 forward, 0.2 m/s^2 right, 1 m/s^2 up:
    # omega^2 = (1 + g) / 0.8; x_zmp = 0.1 - 0.5 / omega^2; y_zmp = 0.2 / omega^2.
    zmp = pendulum_zmp(np.array([[0.1, 0.0, 0.8]]), np.array([[0.5, -0.2, 1.0]]))
    omega2 = (1.0 + GRAVITY) / 0.8
    np.testing.assert_allclose(zmp, [[0.1 - 0.5 / omega2, 0.2 / omega2]], rtol=1e-12)


def test_static_pendulum_zmp_is_the_com_ground_projection():
    com = np.random.default_rng(0).normal(size=(5, 3)) + [0, 0, 2]
    np.testing.assert_allclose(pendulum_zmp(com, np.zeros((5, 3))), com[:, :2])


def test_free_fall_has_no_zmp():
    zmp = pendulum_zmp(np.array([[0.0, 0.0, 0.8]]), np.array([[0.0, 0.0, -GRAVITY]]))
    assert np.isnan(zmp).all()


def test_cop_is_the_force_weighted_mean_of_the_sensor_points():
    points = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.2, 0.1, 0.0], [0.0, 0.1, 0.0]])
    forces = np.array([1.0, 3.0, 0.0, 0.0])
    np.testing.assert_allclose(center_of_pressure(points, forces), [0.15, 0.0])
    np.testing.assert_allclose(center_of_pressure(points, np.ones(4)), [0.1, 0.05])
    assert np.isnan(center_of_pressure(points, np.zeros(4))).all()
    with pytest.raises(InvalidData, match="forces"):
        center_of_pressure(points, -np.ones(4))
    with pytest.raises(ShapeMismatch):
        center_of_pressure(points, np.ones(3))


def test_support_polygon_is_the_convex_hull_counter_clockwise():
    rng = np.random.default_rng(1)
    inner = rng.uniform(0.1, 0.9, (20, 2))
    hull = support_polygon(np.vstack([inner, SQUARE]))
    assert {tuple(p) for p in hull} == {tuple(p) for p in SQUARE}
    edges = np.roll(hull, -1, axis=0) - hull
    area2 = np.sum(hull[:, 0] * np.roll(hull[:, 1], -1) - np.roll(hull[:, 0], -1) * hull[:, 1])
    assert area2 > 0 and len(edges) == 4
    with pytest.raises(InvalidData, match="collinear"):
        support_polygon(np.array([[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]))


def test_msp_and_radius_of_a_rectangle():
    rect = np.array([[0.0, 0.0], [0.4, 0.0], [0.4, 0.2], [0.0, 0.2]])
    np.testing.assert_allclose(polygon_center(rect), [0.2, 0.1])
    assert polygon_radius(rect) == pytest.approx(np.hypot(0.2, 0.1))


def test_inside_outside_and_distance():
    pts = np.array([[0.5, 0.5], [1.5, 0.5], [0.5, -0.25], [np.nan, 0.0]])
    np.testing.assert_array_equal(inside_polygon(pts, SQUARE), [True, False, False, False])
    np.testing.assert_allclose(distance_outside(pts, SQUARE), [0.0, 0.5, 0.25, np.inf])
    assert not inside_polygon(np.array([[0.05, 0.5]]), SQUARE, margin=0.1)[0]


def test_projection_keeps_inside_points_and_moves_outside_ones_onto_the_boundary():
    np.testing.assert_allclose(project_to_polygon(np.array([0.3, 0.6]), SQUARE), [0.3, 0.6])
    np.testing.assert_allclose(project_to_polygon(np.array([2.0, 0.5]), SQUARE), [1.0, 0.5])
    projected = project_to_polygon(np.array([2.0, 0.5]), SQUARE, margin=0.1)
    assert inside_polygon(projected[None], SQUARE)[0]


def test_pendulum_inverse_gives_a_cog_path_whose_pendulum_zmp_is_the_asked_one():
    rng = np.random.default_rng(3)
    rate, height = 120.0, 0.6
    period = np.sqrt(height / GRAVITY)
    zmp = np.cumsum(rng.normal(0.0, 1e-3, (300, 2)), axis=0)
    cog = pendulum_inverse(zmp, period, rate)
    acc = np.zeros((298, 3))
    acc[:, :2] = (cog[2:] - 2 * cog[1:-1] + cog[:-2]) * rate**2
    com = np.column_stack([cog[1:-1], np.full(298, height)])
    np.testing.assert_allclose(pendulum_zmp(com, acc), zmp[1:-1], atol=1e-12)


def test_pendulum_inverse_keeps_a_constant_and_attenuates_a_sinusoid_by_1_plus_w2_t2():
    rate, period, w = 120.0, 0.25, 2 * np.pi
    t = np.arange(2400) / rate
    mid = slice(600, 1800)  # far from the ends, where x = 0 is imposed
    np.testing.assert_allclose(pendulum_inverse(np.full(2400, 0.01), period, rate)[mid], 0.01,
                               rtol=1e-6)
    out = pendulum_inverse(np.sin(w * t), period, rate)
    discrete = 1 + (2 * period * rate * np.sin(w / (2 * rate))) ** 2
    np.testing.assert_allclose(out[mid], np.sin(w * t[mid]) / discrete, atol=1e-9)
    assert discrete == pytest.approx(1 + (w * period) ** 2, rel=1e-3)


def test_pendulum_inverse_rejects_bad_arguments():
    with pytest.raises(InvalidParameter):
        pendulum_inverse(np.zeros(5), 0.0, 120.0)
    with pytest.raises(InvalidData):
        pendulum_inverse(np.array([0.0, np.nan]), 0.25, 120.0)


def test_support_in_force_is_the_hull_of_the_loaded_sensors():
    from core.balance import support_in_force

    left = np.array([[0.0, 0.1], [0.0, 0.14], [0.2, 0.1], [0.2, 0.14]])
    points = np.tile(np.vstack([left, left * [1, -1]]), (4, 1, 1))
    forces = np.array([[40.0] * 8, [40.0] * 4 + [0.0] * 4, [40.0] * 2 + [0.0] * 6,
                       [40.0, 40.0, 40.0, 40.0, 1.0, 1.0, 1.0, 1.0]])
    between = np.array([[0.1, 0.0]] * 4)  # between the feet
    inside, msp = support_in_force(points, forces, between)
    np.testing.assert_array_equal(inside, [True, False, False, False])
    np.testing.assert_allclose(msp[0], [0.1, 0.0], atol=1e-12)
    np.testing.assert_allclose(msp[1], [0.1, 0.12], atol=1e-12)  # the left sole alone
    assert np.isnan(msp[2]).all()  # two loaded sensors: no polygon
    np.testing.assert_allclose(msp[3], msp[1])  # 1 N is below the contact force
    on_left = np.array([[0.1, 0.12]] * 4)
    inside, _ = support_in_force(points, forces, on_left)
    np.testing.assert_array_equal(inside, [True, True, False, True])
