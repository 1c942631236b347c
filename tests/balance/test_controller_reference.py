"""The controller's fast linear algebra equals the SVD form of Eq. (63), step by step.

The reference is the controller computed the straightforward way: J_a^+ by np.linalg.pinv
(an SVD), the base eliminated by np.linalg.solve, the stance sole's polygon as a fresh convex
hull at every step. Both controllers run the same steps, through a joint limit (the saturation
loop) and a lift of the right foot (the CoG brought over the left sole, single support, touch
down).
"""

import numpy as np
import pinocchio as pin
import pytest

import core.balance.controller as controller_module
import core.balance.task_priority as task_priority_module
from core.balance.controller import BalanceController, Support
from core.balance.stance import FeetPlacement, stance_configuration
from core.balance.support import DOUBLE, LEFT
from core.balance.task_priority import FeetFixedJacobians, pinv_solve
from core.sim.humanoid import G1_JOINTS, Humanoid


@pytest.fixture(scope="module")
def h():
    return Humanoid()


def _svd_solve(j, rhs):
    return np.linalg.pinv(j, rcond=1e-6) @ rhs


def _jacobians_by_solve(model, data, q, v_index, primary, secondary):
    """Eqs. (59)-(61) as first written: np.linalg.solve for the base, the rows one by one."""
    jcom = pin.jacobianCenterOfMass(model, data, q, False)
    pin.computeJointJacobians(model, data)
    pin.updateFramePlacements(model, data)
    frame = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    jp = pin.getFrameJacobian(model, data, primary, frame)
    js = pin.getFrameJacobian(model, data, secondary, frame)
    base = -np.linalg.solve(jp[:, :6], jp[:, v_index])
    rot = data.oMf[primary].rotation.T
    feet = js[:, v_index] + js[:, :6] @ base
    feet = np.vstack([rot @ feet[:3], rot @ feet[3:]])
    com = jcom[:, v_index] + jcom[:, :6] @ base
    return FeetFixedJacobians(com=com, feet=feet, base=base, com_position=data.com[0].copy())


def _scenario(h):
    """A staggered stance, its back ankle asked past its limit; then the right foot lifts."""
    ankle = G1_JOINTS.index("r_leg_ankle_pitch_joint")
    demonstrated = h.stance_joints().copy()
    demonstrated[[G1_JOINTS.index(f"{s}_leg_knee_joint") for s in "lr"]] += 0.3
    demonstrated[ankle] = h.lower[ankle] - 0.3
    _, qpos0 = stance_configuration(h, FeetPlacement(0.22, 0.10, (0.22, 0.10), 1.0),
                                    demonstrated)
    swing = np.array([0.15, -0.22, 0.05])
    # the lift is asked for before the CoG is over the left sole: it waits on the sole's hull
    supports = ([Support(DOUBLE, DOUBLE, swing)] * 20 + [Support(DOUBLE, LEFT, swing)] * 10
                + [Support(LEFT, LEFT, swing)] * 120 + [Support(DOUBLE, DOUBLE, swing)] * 20)
    return qpos0, demonstrated, supports


def _run(h, qpos0, q_d, supports):
    c = BalanceController(h, qpos0)
    out, phases, maps = [], [], []
    for k, support in enumerate(supports):
        wave = q_d + 0.2 * np.sin(0.05 * k) * (np.arange(len(q_d)) >= 12)  # the arms move
        out.append(c.step(wave, np.zeros(len(q_d)), 1 / 120, support))
        phases.append(c.phase)
        maps.append(np.concatenate([c.com_shift_map().ravel(), c.nullspace_part(wave - out[-1])]))
    return np.array(out), np.array(phases), np.array(maps)


def test_the_controller_equals_the_svd_form_of_eq_63_step_by_step(h, monkeypatch):
    qpos0, q_d, supports = _scenario(h)
    with monkeypatch.context() as patch:
        patch.setattr(task_priority_module, "pinv_solve", _svd_solve)
        patch.setattr(controller_module, "pinv_solve", _svd_solve)
        patch.setattr(controller_module, "feet_fixed_jacobians", _jacobians_by_solve)
        patch.setattr(BalanceController, "_sole_hull", BalanceController.sole_polygon)
        ref_q, ref_phase, ref_maps = _run(h, qpos0, q_d, supports)
    fast_q, fast_phase, fast_maps = _run(h, qpos0, q_d, supports)
    ankle = G1_JOINTS.index("r_leg_ankle_pitch_joint")
    assert np.isclose(ref_q[:, ankle], h.lower[ankle], atol=2e-3).any()  # a joint was held
    lift = int(np.flatnonzero(ref_phase == LEFT)[0])
    assert lift > 40 and ref_phase[-1] == DOUBLE  # it waited for the CoG, lifted, came down
    np.testing.assert_array_equal(fast_phase, ref_phase)
    np.testing.assert_allclose(fast_q, ref_q, rtol=0, atol=1e-10)
    np.testing.assert_allclose(fast_maps, ref_maps, rtol=0, atol=1e-9)


def test_pinv_solve_equals_the_svd_pseudo_inverse_also_when_rank_deficient():
    rng = np.random.default_rng(7)
    well = rng.normal(size=(8, 23))
    deficient = well.copy()
    deficient[7] = deficient[6]  # rank 7: the Cholesky of J J^T fails or is ill-conditioned
    u, _, vt = np.linalg.svd(well, full_matrices=False)
    cut = u @ np.diag([1, 1, 1, 1, 1, 1, 1, 1e-7]) @ vt  # pinv cuts its last direction
    for j in (well, deficient, cut):
        rhs = rng.normal(size=(8, 3))
        expected = np.linalg.pinv(j, rcond=1e-6) @ rhs
        np.testing.assert_allclose(pinv_solve(j, rhs), expected, rtol=0,
                                   atol=1e-12 * np.abs(expected).max())
        np.testing.assert_allclose(pinv_solve(j, rhs[:, 0]), expected[:, 0], rtol=0,
                                   atol=1e-12 * np.abs(expected).max())
