import numpy as np
import pinocchio as pin
import pytest

from core.balance.controller import BalanceController
from core.balance.stance import FeetPlacement, stance_configuration
from core.balance.task_priority import (
    CoMReference,
    augmented_jacobian,
    feet_fixed_jacobians,
    nullspace_projector,
    pole_placement_gains,
    task_priority_velocity,
)
from core.balance.zmp import inside_polygon, polygon_center
from core.errors import InvalidParameter
from core.sim.humanoid import FOOT_BODIES, G1_JOINTS, Humanoid


@pytest.fixture(scope="module")
def h() -> Humanoid:
    return Humanoid()


def _frames(h: Humanoid) -> tuple[int, int]:
    m = h.pin_model
    return (m.getFrameId(FOOT_BODIES["l"], pin.BODY), m.getFrameId(FOOT_BODIES["r"], pin.BODY))


def _stance_q(h: Humanoid, rng: np.random.Generator) -> np.ndarray:
    joints = h.stance_joints() + rng.normal(0.0, 0.1, h.njoints)
    return h.pin_configuration(h.standing_qpos(np.clip(joints, h.lower, h.upper)))


def _anchored(h: Humanoid, q: np.ndarray, joints: np.ndarray, primary: int) -> np.ndarray:
    """q with new joints and the base moved so that the primary foot keeps its pose."""
    m, d = h.pin_model, h.pin_model.createData()
    pin.framesForwardKinematics(m, d, q)
    anchor = d.oMf[primary].copy()
    out = q.copy()
    out[h.pin_q_index] = joints
    pin.framesForwardKinematics(m, d, out)
    fix = anchor * d.oMf[primary].inverse()
    out[:7] = pin.SE3ToXYZQUAT(fix * pin.XYZQUATToSE3(out[:7]))
    return out


def test_com_jacobian_with_fixed_foot_matches_finite_differences(h):
    rng = np.random.default_rng(0)
    primary, secondary = _frames(h)
    q = _stance_q(h, rng)
    jac = feet_fixed_jacobians(
        h.pin_model, h.pin_model.createData(), q, h.pin_v_index, primary, secondary
    )
    dq, eps = rng.normal(size=h.njoints), 1e-6
    d = h.pin_model.createData()
    plus = _anchored(h, q, q[h.pin_q_index] + eps * dq, primary)
    minus = _anchored(h, q, q[h.pin_q_index] - eps * dq, primary)
    fd = pin.centerOfMass(h.pin_model, d, plus) - pin.centerOfMass(h.pin_model, d, minus)
    np.testing.assert_allclose(jac.com @ dq, fd / (2 * eps), atol=1e-6)


def test_relative_foot_jacobian_matches_finite_differences(h):
    rng = np.random.default_rng(1)
    primary, secondary = _frames(h)
    q = _stance_q(h, rng)
    m, d = h.pin_model, h.pin_model.createData()
    jac = feet_fixed_jacobians(m, d, q, h.pin_v_index, primary, secondary)
    dq, eps = rng.normal(size=h.njoints), 1e-6

    def relative(joints: np.ndarray) -> pin.SE3:
        qq = _anchored(h, q, joints, primary)
        pin.framesForwardKinematics(m, d, qq)
        return d.oMf[primary].actInv(d.oMf[secondary])

    a, b = relative(q[h.pin_q_index] - eps * dq), relative(q[h.pin_q_index] + eps * dq)
    lin = (b.translation - a.translation) / (2 * eps)
    ang = pin.log3(b.rotation @ a.rotation.T) / (2 * eps)
    np.testing.assert_allclose(jac.feet @ dq, np.concatenate([lin, ang]), atol=1e-5)


def test_nullspace_term_never_moves_the_com_or_the_feet(h):
    rng = np.random.default_rng(2)
    primary, secondary = _frames(h)
    for _ in range(5):
        q = _stance_q(h, rng)
        jac = feet_fixed_jacobians(
            h.pin_model, h.pin_model.createData(), q, h.pin_v_index, primary, secondary
        )
        j_a = augmented_jacobian(jac.com[:2], jac.feet)
        qdot_d = rng.normal(size=h.njoints)
        np.testing.assert_allclose(j_a @ nullspace_projector(j_a) @ qdot_d, 0.0, atol=1e-10)


def test_task_priority_velocity_realises_the_task_and_keeps_the_null_space_part(h):
    rng = np.random.default_rng(3)
    primary, secondary = _frames(h)
    jac = feet_fixed_jacobians(
        h.pin_model, h.pin_model.createData(), _stance_q(h, rng), h.pin_v_index, primary, secondary
    )
    j_a = augmented_jacobian(jac.com[:2], jac.feet)
    xdot_a, qdot_d = rng.normal(size=8), rng.normal(size=h.njoints)
    qdot_r = task_priority_velocity(j_a, xdot_a, qdot_d)
    np.testing.assert_allclose(j_a @ qdot_r, xdot_a, atol=1e-9)
    projector = nullspace_projector(j_a)
    np.testing.assert_allclose(projector @ qdot_r, projector @ qdot_d, atol=1e-9)


def test_pole_placement_puts_the_closed_loop_poles_where_asked():
    omega, poles = 4.0, (-3.0, -5.0)
    k1, k2 = pole_placement_gains(poles, omega)
    roots = np.roots([1.0, omega**2 * k2, -(omega**2) * (1 - k1)])
    np.testing.assert_allclose(sorted(roots.real), sorted(poles))
    with pytest.raises(InvalidParameter):
        pole_placement_gains((1.0, -1.0), omega)


def test_com_reference_converges_to_the_msp_with_its_zmp_inside_the_polygon():
    polygon = np.array([[-0.06, -0.15], [0.13, -0.15], [0.13, 0.15], [-0.06, 0.15]])
    msp = polygon_center(polygon)
    ref = CoMReference(np.array([0.08, -0.08]), polygon, msp)  # inside the capture region
    zmps = []
    for _ in range(600):
        ref.step(0.6, 0.005)
        zmps.append(ref.zmp)
    np.testing.assert_allclose(ref.position, msp, atol=1e-4)
    assert inside_polygon(np.array(zmps), polygon).all()


def test_controller_keeps_the_feet_and_the_com_over_200_random_steps(h):
    rng = np.random.default_rng(4)
    qpos0 = h.standing_qpos(h.stance_joints())
    controller = BalanceController(h, qpos0)
    m, d = h.pin_model, h.pin_model.createData()
    primary, secondary = _frames(h)
    pin.framesForwardKinematics(m, d, controller.q)
    start = d.oMf[primary].actInv(d.oMf[secondary])
    target = controller.joints + rng.normal(0.0, 0.2, h.njoints)
    for _ in range(200):
        controller.step(target, np.zeros(h.njoints), 1 / 120)
    pin.framesForwardKinematics(m, d, controller.q)
    end = d.oMf[primary].actInv(d.oMf[secondary])
    assert np.linalg.norm(pin.log6(start.actInv(end)).vector) < 1e-3
    com = pin.centerOfMass(m, d, controller.q)
    np.testing.assert_allclose(com[:2], controller.reference.position, atol=5e-3)


def _com_and_feet_change(h, controller, dq, eps):
    """CoM ground-plane change (2,) and relative foot twist change (6,) for joints + eps dq."""
    m, d = h.pin_model, h.pin_model.createData()
    primary, secondary = _frames(h)
    moved = _anchored(h, controller.q, controller.joints + eps * dq, primary)
    pin.framesForwardKinematics(m, d, controller.q)
    feet0 = d.oMf[primary].actInv(d.oMf[secondary])
    com0 = pin.centerOfMass(m, d, controller.q)[:2]
    pin.framesForwardKinematics(m, d, moved)
    feet1 = d.oMf[primary].actInv(d.oMf[secondary])
    com1 = pin.centerOfMass(m, d, moved)[:2]
    return com1 - com0, pin.log6(feet0.actInv(feet1)).vector


def test_controller_nullspace_part_moves_neither_the_com_nor_the_feet(h):
    rng = np.random.default_rng(11)
    controller = BalanceController(h, h.standing_qpos(h.stance_joints()))
    dq = controller.nullspace_part(rng.normal(0.0, 1.0, h.njoints))
    np.testing.assert_allclose(controller.nullspace_part(dq), dq, atol=1e-9)
    eps = 1e-6
    dcom, dfeet = _com_and_feet_change(h, controller, dq, eps)
    assert np.linalg.norm(dcom) < 1e-3 * eps * np.linalg.norm(dq)
    assert np.linalg.norm(dfeet) < 1e-3 * eps * np.linalg.norm(dq)


def test_controller_com_shift_moves_the_com_by_the_asked_amount_and_not_the_feet(h):
    rng = np.random.default_rng(12)
    controller = BalanceController(h, h.standing_qpos(h.stance_joints()))
    controller.step(
        controller.joints + rng.normal(0.0, 0.1, h.njoints), np.zeros(h.njoints), 1 / 120
    )
    dc = rng.normal(0.0, 1.0, 2)
    dq = controller.com_shift_map() @ dc
    eps = 1e-6
    dcom, dfeet = _com_and_feet_change(h, controller, dq, eps)
    np.testing.assert_allclose(dcom / eps, dc, rtol=1e-3, atol=1e-6)
    assert np.linalg.norm(dfeet) < 1e-3 * eps * np.linalg.norm(dq)


def test_the_reference_projection_equals_project_to_polygon():
    from core.balance import CoMReference, project_to_polygon

    rng = np.random.default_rng(4)
    polygon = np.array([[-0.06, -0.14], [0.13, -0.14], [0.13, 0.14], [-0.06, 0.14]])
    ref = CoMReference(np.zeros(2), polygon, np.array([0.035, 0.0]), margin=0.02)
    for point in rng.uniform(-0.3, 0.3, (200, 2)):
        np.testing.assert_allclose(
            ref._project(point), project_to_polygon(point, polygon, 0.02), atol=1e-12
        )
    other = polygon * 0.5
    ref.polygon = other  # a new polygon object: the edges are computed again
    point = np.array([0.2, 0.2])
    np.testing.assert_allclose(
        ref._project(point), project_to_polygon(point, other, 0.02), atol=1e-12
    )


def test_a_demonstration_past_a_joint_limit_keeps_the_feet_and_the_limit(h):
    # a staggered stance whose back ankle the person bends 0.3 rad past the robot's
    # dorsiflexion limit (the stance is placed with that ankle at the limit): the controller
    # holds the ankle there and keeps the feet and the CoG with the other joints (clipping the
    # ankle instead tilted the back foot by 0.12 rad against the front one)
    ankle = G1_JOINTS.index("r_leg_ankle_pitch_joint")
    demonstrated = h.stance_joints().copy()
    demonstrated[[G1_JOINTS.index(f"{s}_leg_knee_joint") for s in "lr"]] += 0.5
    demonstrated[ankle] = h.lower[ankle] - 0.3
    q0, qpos0 = stance_configuration(h, FeetPlacement(0.24, 0.22, (0.24, 0.22), 1.0), demonstrated)
    assert q0[ankle] == pytest.approx(h.lower[ankle], abs=2e-3)  # the case: at the limit
    controller = BalanceController(h, qpos0)
    m, d = h.pin_model, h.pin_model.createData()
    primary, secondary = _frames(h)
    pin.framesForwardKinematics(m, d, controller.q)
    start = d.oMf[primary].actInv(d.oMf[secondary])
    for _ in range(240):
        out = controller.step(demonstrated, np.zeros(h.njoints), 1 / 120)
        assert np.all(out >= h.lower) and np.all(out <= h.upper)
    assert out[ankle] == pytest.approx(h.lower[ankle], abs=2e-3)  # held at the limit
    pin.framesForwardKinematics(m, d, controller.q)
    end = d.oMf[primary].actInv(d.oMf[secondary])
    assert np.linalg.norm(pin.log6(start.actInv(end)).vector) < 1e-6  # the feet kept
    com = pin.centerOfMass(m, d, controller.q)
    np.testing.assert_allclose(com[:2], controller.reference.position, atol=1e-3)
