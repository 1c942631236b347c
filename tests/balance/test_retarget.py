import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

import core.balance as balance
from core.balance.retarget import (
    CALIBRATION,
    Retargeter,
    calibration_configuration,
    compose,
    decompose,
    joint_groups,
)
from core.balance.skeleton import MOTIONS, body_poses, demonstrate
from core.balance.tracks import PARTS, SkeletonTracks
from core.sim.humanoid import G1_JOINTS, Humanoid


@pytest.fixture(scope="module")
def h() -> Humanoid:
    return Humanoid()


def test_every_name_in_all_exists():
    assert [n for n in balance.__all__ if not hasattr(balance, n)] == []


def test_euler_decomposition_round_trips_within_joint_limits(h):
    rng = np.random.default_rng(0)
    for group in joint_groups(h):
        lo, hi = group.lower + 1e-3, group.upper - 1e-3
        if len(group.joints) == 3:  # keep the middle Euler angle off the gimbal lock
            mid = np.pi / 2 - 0.05 - np.abs(group.offsets[1])
            lo[1], hi[1] = max(lo[1], -mid), min(hi[1], mid)
        for _ in range(50):
            q = rng.uniform(lo, hi)
            np.testing.assert_allclose(decompose(group, compose(group, q)), q, atol=1e-9,
                                       err_msg=str(group.joints))


def test_compose_equals_the_robot_kinematics(h):
    rng = np.random.default_rng(1)
    m, d = h.pin_model, h.pin_model.createData()
    q = calibration_configuration(h)
    joints = rng.uniform(h.lower, h.upper)
    q[h.pin_q_index] = joints
    pin.framesForwardKinematics(m, d, q)
    links = {"torso": "torso_link", "l_upper_arm": "l_shoulder_yaw_link",
             "pelvis": "pelvis", "l_upper_leg": "l_hip_yaw_link"}
    for group in joint_groups(h):
        if group.parent not in links or group.child not in links:
            continue
        rel = (d.oMf[m.getFrameId(links[group.parent])].rotation.T
               @ d.oMf[m.getFrameId(links[group.child])].rotation)
        mine = compose(group, joints[[G1_JOINTS.index(n) for n in group.joints]])
        np.testing.assert_allclose(mine, rel, atol=1e-12)


def test_shoulder_pre_rotation_is_the_models_tilt(h):
    # The MJCF tilts the shoulder pitch frame by quaternion (0.990268, +-0.139172, 0, 0).
    tilt = 2 * np.arcsin(0.139172)
    groups = {g.joints[0]: g for g in joint_groups(h)}
    for side, sign in (("l", 1.0), ("r", -1.0)):
        g = groups[f"{side}_shoulder_pitch_joint"]
        assert g.sequence == "YXZ"
        np.testing.assert_allclose(Rotation.from_matrix(g.pre).as_rotvec(), [sign * tilt, 0, 0],
                                   atol=1e-5)
        assert g.offsets[1] == pytest.approx(-sign * tilt, abs=1e-5)


def test_calibration_pose_retargets_to_the_calibration_joints(h):
    identity = np.tile([1.0, 0.0, 0.0, 0.0], (2, len(PARTS), 1))
    tracks = SkeletonTracks(30.0, PARTS, np.zeros((2, len(PARTS), 3)), identity)
    q = Retargeter(h).joints(tracks)
    expected = np.array([CALIBRATION.get(n, 0.0) for n in G1_JOINTS])
    np.testing.assert_allclose(q, np.tile(expected, (2, 1)), atol=1e-12)


def test_retargeted_shoulders_reproduce_the_demonstrators_upper_arm(h):
    motion, duration = MOTIONS["waving_squat"]
    retargeter = Retargeter(h)
    tracks = demonstrate("waving_squat", np.random.default_rng(2), 0.0, 0.0)
    q = retargeter.joints(tracks)
    k = 40
    _, mats = body_poses(*motion(k / tracks.fps))
    torso, arm = mats[PARTS.index("torso")], mats[PARTS.index("l_upper_arm")]
    cal = retargeter.calibration
    wanted = (torso @ cal["torso"]).T @ (arm @ cal["l_upper_arm"])
    group = next(g for g in retargeter.groups if g.joints[0] == "l_shoulder_pitch_joint")
    got = compose(group, q[k, [G1_JOINTS.index(n) for n in group.joints]])
    np.testing.assert_allclose(got, wanted, atol=1e-9)
