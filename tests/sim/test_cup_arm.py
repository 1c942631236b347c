import mujoco
import numpy as np
import pytest

from core.errors import ShapeMismatch
from core.sim.cup_arm import CUP_ARM_JOINTS, REST_POSTURE, CupArm


@pytest.fixture(scope="module")
def arm() -> CupArm:
    return CupArm()


def test_joints_are_the_same_in_both_engines(arm):
    names = [arm.model.joint(i).name for i in range(arm.model.njnt)]
    assert names == list(CUP_ARM_JOINTS)
    assert arm.pin_model.nq == 7


def test_pinocchio_and_mujoco_agree_on_the_cup_pose(arm):
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = rng.uniform(arm.lower, arm.upper)
        p_pin, r_pin = arm.cup_pose(q)
        p_mj, r_mj = arm.cup_pose_mujoco(q)
        np.testing.assert_allclose(p_pin, p_mj, atol=1e-12)
        np.testing.assert_allclose(r_pin, r_mj, atol=1e-12)


def test_link_lengths_are_the_iiwa14s(arm):
    # arm straight up: the flange sits at 0.36 + 0.42 + 0.40 + 0.126 m
    data = mujoco.MjData(arm.model)
    mujoco.mj_kinematics(arm.model, data)
    assert data.site("flange").xpos == pytest.approx([0.0, 0.0, 1.306], abs=1e-12)


def test_ik_follows_a_path_with_the_cup_upright(arm):
    s = np.linspace(0, 1, 60)[:, None]
    path = np.array([0.72, -0.25, 0.18]) + s * np.array([-0.05, 0.5, 0.08]) \
        + np.sin(np.pi * s) * np.array([0.05, 0.0, 0.1])
    res = arm.ik(path)
    assert res.position_error.max() < 1e-4
    assert res.orientation_error.max() < 1e-3
    # the MuJoCo replay of the joint path puts the cup on the path too
    np.testing.assert_allclose(arm.cup_positions_mujoco(res.q), path, atol=1e-4)
    assert np.all(res.q >= arm.lower) and np.all(res.q <= arm.upper)
    assert np.abs(np.diff(res.q, axis=0)).max() < 0.1  # a continuous joint path


def test_rest_posture_holds_the_cup_upright(arm):
    _, r = arm.cup_pose(REST_POSTURE)
    np.testing.assert_allclose(r, np.eye(3), atol=1e-3)


def test_bad_shapes_are_rejected(arm):
    with pytest.raises(ShapeMismatch):
        arm.cup_pose(np.zeros(6))
    with pytest.raises(ShapeMismatch):
        arm.ik(np.zeros((4, 2)))
