import mujoco
import numpy as np
import pytest

from core.errors import ShapeMismatch
from core.sim.cup_arm import (
    CUP_ARM_JOINTS,
    CUP_ARM_TIMESTEP,
    IIWA14_TORQUE_LIMIT,
    IIWA14_VELOCITY_LIMIT,
    REST_POSTURE,
    CupArm,
)


@pytest.fixture(scope="module")
def arm() -> CupArm:
    return CupArm()


def test_joints_are_the_same_in_both_engines(arm):
    names = [arm.model.joint(i).name for i in range(arm.model.njnt)]
    assert names == list(CUP_ARM_JOINTS)
    assert arm.pin_model.nq == 7


def test_the_declared_step_is_the_models(arm):
    assert arm.timestep == CUP_ARM_TIMESTEP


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


# ------------------------------------------------------------------ the arm as a plant
def _hold(arm: CupArm, steps: int, k: int = 1) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A reference resting at REST_POSTURE, with gravity feed-forward, (k, steps, 7) each."""
    q = np.broadcast_to(REST_POSTURE, (k, steps, 7)).copy()
    g = arm.path_dynamics(REST_POSTURE[None], np.zeros((1, 7)), np.zeros((1, 7))).g[0]
    return q, np.zeros_like(q), np.broadcast_to(g, q.shape).copy()


def test_at_rest_the_arm_holds_still_and_the_cup_feels_gravity_only(arm):
    run = arm.execute(*_hold(arm, 500), REST_POSTURE)
    assert np.abs(run.q - REST_POSTURE).max() < 1e-9
    _, rot = arm.cup_pose_mujoco(REST_POSTURE)
    np.testing.assert_allclose(run.specific_force[0], np.broadcast_to(
        rot.T @ [0.0, 0.0, 9.81], (500, 3)), atol=1e-6)


def test_path_dynamics_equals_mujocos_inverse_dynamics_at_any_speed(arm):
    # tau = A s'' + B s'^2 + D s' + G must equal mj_inverse(q, q' s', q' s'' + q'' s'^2)
    rng = np.random.default_rng(1)
    q = rng.uniform(-1, 1, (5, 7))
    dq, ddq = rng.normal(size=(2, 5, 7))
    pd = arm.path_dynamics(q, dq, ddq)
    data = mujoco.MjData(arm.model)
    for k in range(5):
        sd, sdd = rng.uniform(0.1, 2.0), rng.normal()
        data.qpos[:], data.qvel[:] = q[k], dq[k] * sd
        data.qacc[:] = dq[k] * sdd + ddq[k] * sd**2
        mujoco.mj_inverse(arm.model, data)
        tau = pd.torque(np.array(sd), np.array(sdd), np.array(k))
        np.testing.assert_allclose(tau, data.qfrc_inverse, rtol=1e-9, atol=1e-9)


def test_a_commanded_step_in_speed_is_not_executed_instantaneously(arm):
    # joint 1 commanded from rest to 1 rad/s in one step: the reference's feed-forward asks
    # for 1000 rad/s^2, the motors' torque limit allows far less, so the arm lags and its
    # acceleration stays bounded by tau_max / M
    steps, dt = 300, arm.timestep
    q, qd, tau = _hold(arm, steps)
    t = np.arange(1, steps + 1) * dt
    q[0, :, 0] += t - dt
    qd[0, :, 0] = 1.0
    pd = arm.path_dynamics(REST_POSTURE[None], np.eye(7)[:1], np.zeros((1, 7)))
    tau[0, 0] += pd.a[0] * (1.0 / dt)
    run = arm.execute(q, qd, tau, REST_POSTURE)
    assert run.torque_ratio[0] == pytest.approx(1.0)  # the motors saturate
    assert run.qd[0, 0, 0] < 0.5  # not at speed after one step
    acc = np.diff(run.qd[0, :, 0]) / dt
    data = mujoco.MjData(arm.model)
    data.qpos[:] = REST_POSTURE
    mujoco.mj_forward(arm.model, data)
    mass = np.zeros((7, 7))
    mujoco.mj_fullM(arm.model, data, mass)
    bound = 2 * IIWA14_TORQUE_LIMIT[0] / mass[0, 0]  # rad/s^2, with margin for coupling
    assert np.abs(acc).max() < bound
    assert abs(run.qd[0, -1, 0] - 1.0) < 1e-3  # it catches up with the reference


def test_joint_torques_stay_within_the_iiwa_limits_along_an_executed_profile(arm):
    # a fast sinusoidal swing of every joint asks for more than the motors have
    steps, dt = 800, arm.timestep
    t = np.arange(1, steps + 1)[:, None] * dt
    w = 2 * np.pi * 3.0
    q = REST_POSTURE + 0.3 * np.sin(w * t) * np.ones(7)
    qd = 0.3 * w * np.cos(w * t) * np.ones(7)
    qdd = -0.3 * w**2 * np.sin(w * t) * np.ones(7)
    tau = np.array([arm.path_dynamics(q[i:i + 1], qd[i:i + 1], np.zeros((1, 7))).g[0]
                    + _mass(arm, q[i]) @ qdd[i] for i in range(steps)])
    run = arm.execute(q[None], qd[None], tau[None], REST_POSTURE)
    assert np.all(np.abs(run.torque) <= IIWA14_TORQUE_LIMIT + 1e-9)
    assert run.torque_ratio[0] == pytest.approx(1.0)


def _mass(arm: CupArm, q: np.ndarray) -> np.ndarray:
    data = mujoco.MjData(arm.model)
    data.qpos[:] = q
    mujoco.mj_forward(arm.model, data)
    m = np.zeros((7, 7))
    mujoco.mj_fullM(arm.model, data, m)
    return m


def test_servo_gains_scale_with_the_joint_inertia(arm):
    kp, kd = arm.servo_gains
    inertia = np.diag(_mass(arm, REST_POSTURE))
    w = 2 * np.pi * arm.gains.bandwidth_hz
    np.testing.assert_allclose(kp / inertia, w**2)
    np.testing.assert_allclose(kd / inertia, 2 * arm.gains.damping_ratio * w)
    np.testing.assert_allclose(-arm.model.actuator_biasprm[:, 1], kp)


def test_the_mjcf_torque_limits_are_the_iiwa14s(arm):
    np.testing.assert_array_equal(arm.model.actuator_forcerange[:, 1], IIWA14_TORQUE_LIMIT)
    assert np.all(IIWA14_VELOCITY_LIMIT < np.deg2rad(136))


def test_an_executed_run_reads_each_joint_and_sensor_where_mujoco_keeps_it(arm):
    # the same controls stepped by hand on one MjData, each figure read by its name (qvel of
    # the joint, the joint's actuator force, the cup's sensors), against execute's arrays
    # (mujoco.rollout's state and sensor data sliced by the arm's precomputed layout)
    rng = np.random.default_rng(4)
    steps = 60
    q_ref = REST_POSTURE + 0.05 * np.cumsum(rng.standard_normal((1, steps, 7)), axis=1) / steps
    qd_ref = 0.3 * rng.standard_normal((1, steps, 7))
    tau_ff = 5.0 * rng.standard_normal((1, steps, 7))
    run = arm.execute(q_ref, qd_ref, tau_ff, REST_POSTURE)
    kp, kd = arm.servo_gains
    m = arm.model
    data = mujoco.MjData(m)
    for j, name in enumerate(CUP_ARM_JOINTS):
        data.qpos[m.joint(name).qposadr[0]] = REST_POSTURE[j]
    actuator = [int(np.flatnonzero(m.actuator_trnid[:, 0] == m.joint(n).id)[0])
                for n in CUP_ARM_JOINTS]
    for t in range(steps):
        data.ctrl[actuator] = tau_ff[0, t] + kp * q_ref[0, t] + kd * qd_ref[0, t]
        mujoco.mj_step(m, data)
        for j, name in enumerate(CUP_ARM_JOINTS):
            assert run.q[0, t, j] == data.qpos[m.joint(name).qposadr[0]]
            assert run.qd[0, t, j] == data.qvel[m.joint(name).dofadr[0]]
            assert run.torque[0, t, j] == data.actuator_force[actuator[j]]
        np.testing.assert_array_equal(run.specific_force[0, t], data.sensor("cup_accel").data)
        np.testing.assert_array_equal(run.cup_position[0, t], data.sensor("cup_pos").data)
        np.testing.assert_array_equal(run.cup_axis[0, t], data.sensor("cup_axis").data)
