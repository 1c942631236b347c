import mujoco
import numpy as np
import pytest

from core.balance.zmp import center_of_pressure
from core.errors import InvalidParameter, ShapeMismatch
from core.sim.humanoid import G1_JOINTS, Humanoid, build_scene_spec, g1_mjcf_path


@pytest.fixture(scope="module")
def h() -> Humanoid:
    return Humanoid()


def _random_qpos(h: Humanoid, rng: np.random.Generator) -> np.ndarray:
    quat = rng.normal(size=4)
    return h.qpos_from_joints(rng.uniform(h.lower, h.upper), rng.normal(size=3),
                              quat / np.linalg.norm(quat))


def test_model_is_the_23_dof_g1_with_4_sole_sensors_per_foot(h):
    assert g1_mjcf_path().is_file()
    assert h.model.nu == len(G1_JOINTS) == 23
    kinds = h.model.sensor_type
    touch = [i for i in range(h.model.nsensor) if kinds[i] == mujoco.mjtSensor.mjSENS_TOUCH]
    assert len(touch) == 8
    assert h.pin_model.nv == h.model.nv == 29


def test_pinocchio_com_equals_mujoco_at_random_configurations(h):
    rng = np.random.default_rng(1)
    for _ in range(20):
        qpos = _random_qpos(h, rng)
        np.testing.assert_allclose(h.com_pin(qpos), h.com_mujoco(qpos), atol=1e-9)


def test_pinocchio_com_jacobian_equals_mujoco_at_random_configurations(h):
    rng = np.random.default_rng(2)
    for _ in range(20):
        qpos = _random_qpos(h, rng)
        np.testing.assert_allclose(h.com_jacobian_pin(qpos), h.com_jacobian_mujoco(qpos),
                                   atol=1e-9)


def test_com_jacobian_matches_finite_differences(h):
    rng = np.random.default_rng(3)
    qpos = _random_qpos(h, rng)
    qvel = rng.normal(size=h.model.nv)
    eps = 1e-6
    moved = qpos.copy()
    mujoco.mj_integratePos(h.model, moved, qvel, eps)
    fd = (h.com_mujoco(moved) - h.com_mujoco(qpos)) / eps
    np.testing.assert_allclose(h.com_jacobian_mujoco(qpos) @ qvel, fd, atol=1e-5)


def test_standing_robot_cop_equals_com_ground_projection(h):
    q = h.stance_joints()
    data = mujoco.MjData(h.model)
    data.qpos[:] = h.standing_qpos(q)
    data.ctrl[:] = q
    for _ in range(int(1.5 / h.model.opt.timestep)):
        mujoco.mj_step(h.model, data)
    forces, points = h.sole_forces(data), h.sole_points(data)
    cop = center_of_pressure(points.reshape(8, 3), forces.reshape(8))
    com = h.com_mujoco(data.qpos.copy())
    np.testing.assert_allclose(cop, com[:2], atol=3e-3)
    assert forces.sum() == pytest.approx(h.mass * 9.81, rel=0.01)


def test_sole_sensor_cop_equals_contact_force_cop(h):
    q = h.stance_joints()
    data = mujoco.MjData(h.model)
    data.qpos[:] = h.standing_qpos(q)
    data.ctrl[:] = q
    for _ in range(200):
        mujoco.mj_step(h.model, data)
    force = np.zeros(6)
    pts, fz = [], []
    for i, c in enumerate(data.contact[: data.ncon]):
        mujoco.mj_contactForce(h.model, data, i, force)
        pts.append(c.pos.copy())
        fz.append(force[0])
    reference = center_of_pressure(np.array(pts), np.array(fz))
    sensors = center_of_pressure(h.sole_points(data).reshape(8, 3),
                                 h.sole_forces(data).reshape(8))
    np.testing.assert_allclose(sensors, reference, atol=2e-3)


def test_bad_inputs_raise_project_errors(h):
    with pytest.raises(InvalidParameter, match="timestep"):
        build_scene_spec(0.5)
    with pytest.raises(ShapeMismatch, match="qpos"):
        h.com_mujoco(np.zeros(3))
