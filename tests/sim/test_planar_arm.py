"""The planar arm: MuJoCo and pinocchio agree, and the Jacobian is the derivative of the tip."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidParameter, ShapeMismatch
from core.sim.planar_arm import (
    PlanarArm,
    follow_tip_path,
    link_points,
    semicircle_configuration,
    tip_jacobians,
    tip_positions,
)


@pytest.fixture(scope="module")
def arm() -> PlanarArm:
    return PlanarArm()


def test_pinocchio_tip_jacobian_matches_finite_differences_of_mujoco_tip(arm):
    rng = np.random.default_rng(0)
    h = 1e-6
    for q in rng.uniform(-1.5, 1.5, size=(5, arm.n_links)):
        fd = np.empty((2, arm.n_links))
        for j in range(arm.n_links):
            dq = np.zeros(arm.n_links)
            dq[j] = h
            fd[:, j] = (arm.mujoco_tip_position(q + dq) - arm.mujoco_tip_position(q - dq)) / (2 * h)
        np.testing.assert_allclose(arm.tip_jacobian(q), fd, atol=1e-8)


def test_mujoco_site_pinocchio_frame_and_numpy_kinematics_agree(arm):
    rng = np.random.default_rng(1)
    qs = rng.uniform(-np.pi, np.pi, size=(6, arm.n_links))
    batch = tip_positions(qs)
    for q, tip in zip(qs, batch, strict=True):
        np.testing.assert_allclose(arm.mujoco_tip_position(q), arm.tip_position(q), atol=1e-12)
        np.testing.assert_allclose(tip, arm.tip_position(q), atol=1e-12)
    np.testing.assert_allclose(arm.replay(qs), link_points(qs), atol=1e-12)


def test_extended_arm_reaches_one_metre_along_x(arm):
    np.testing.assert_allclose(arm.tip_position(np.zeros(10)), [1.0, 0.0], atol=1e-15)


def test_semicircle_links_are_chords_of_a_half_circle():
    q = semicircle_configuration(10)
    pts = link_points(q)
    diameter = 0.1 / np.sin(np.pi / 20)
    np.testing.assert_allclose(pts[-1], [0.0, diameter], atol=1e-12)
    centre = np.array([0.0, diameter / 2])
    np.testing.assert_allclose(np.linalg.norm(pts - centre, axis=1), diameter / 2, atol=1e-12)


def test_bad_arguments_are_rejected(arm):
    with pytest.raises(InvalidParameter, match="n_links"):
        PlanarArm(n_links=0)
    with pytest.raises(ShapeMismatch, match="q must"):
        arm.tip_position(np.zeros(3))


def test_numpy_tip_jacobians_equal_pinocchios():
    arm = PlanarArm(7, 0.13)
    qs = np.random.default_rng(3).uniform(-np.pi, np.pi, size=(5, 7))
    batch = tip_jacobians(qs, 0.13)
    for q, jac in zip(qs, batch, strict=True):
        np.testing.assert_allclose(jac, arm.tip_jacobian(q), atol=1e-14)


def test_following_a_tip_path_puts_the_tip_on_it_with_small_joint_steps():
    u = np.linspace(0.0, 1.0, 200)
    path = np.stack([0.3 + 0.3 * np.cos(2 * u), 0.2 + 0.4 * u], axis=1)
    q, err = follow_tip_path(path, semicircle_configuration(10))
    assert err.max() < 1e-9
    np.testing.assert_allclose(tip_positions(q), path, atol=1e-9)
    # the arm is redundant: each sample moves the joints no more than the tip needs
    tip_step = np.linalg.norm(np.diff(path, axis=0), axis=1).max()
    assert np.abs(np.diff(q, axis=0)).max() < 10 * tip_step / 0.1
