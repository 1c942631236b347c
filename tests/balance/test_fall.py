"""The fall rule in MuJoCo: a balanced deep squat is no fall, a robot pushed over is one."""

import numpy as np
import pytest

from core.balance import FALL_MARGIN, FallRule, deepest_squat, fall_rule, play_references
from core.balance.squat import squat_pose
from core.sim.humanoid import Humanoid

RATE = 120.0


@pytest.fixture(scope="module")
def h():
    return Humanoid()


def _ramp(q0, target, seconds, hold):
    n = round(seconds * RATE)
    w = 0.5 * (1.0 - np.cos(np.pi * np.arange(1, n + 1) / n))
    return np.vstack([q0 + w[:, None] * (target - q0), np.tile(target, (round(hold * RATE), 1))])


def test_the_fall_height_is_the_deepest_squat_measured(h):
    depth = deepest_squat(h)
    assert depth.held[-1] or depth.knee < depth.knees_tried[-1]
    assert fall_rule(h).min_pelvis_height == pytest.approx(depth.pelvis_height - FALL_MARGIN)
    assert depth.pelvis_height < 0.45  # deeper than the old fixed 0.45 m


def test_a_balanced_deep_squat_is_not_a_fall(h):
    q0 = h.stance_joints()
    target, _ = squat_pose(h, 2.0)
    ref = _ramp(q0, target, 2.5, 1.0)
    rollout = play_references(h, h.standing_qpos(q0), ref, RATE, fall=fall_rule(h))
    assert not rollout.fell
    assert (rollout.sole_forces[-1] > 2.0).all()  # both feet loaded, every sensor
    old = play_references(h, h.standing_qpos(q0), ref, RATE, fall=FallRule(0.45))
    assert old.fell  # the old fixed 0.45 m pelvis height called this squat a fall


def test_a_robot_pushed_over_has_fallen(h):
    q0 = h.stance_joints()
    qpos0 = h.standing_qpos(q0)
    qvel0 = np.zeros(h.model.nv)
    qvel0[1] = 1.5  # [m/s] sideways: a hard shove
    ref = np.tile(q0, (round(3.0 * RATE), 1))
    pushed = play_references(h, qpos0, ref, RATE, fall=fall_rule(h), qvel0=qvel0)
    assert pushed.fell and pushed.fall_time is not None and pushed.fall_time < 3.0
    assert pushed.pelvis_height[-1] > fall_rule(h).min_pelvis_height  # caught by a contact
    still = play_references(h, qpos0, ref, RATE, fall=fall_rule(h))
    assert not still.fell  # the same stance, not pushed, stands


def test_fall_rule_bounds():
    with pytest.raises(Exception, match="min_pelvis_height"):
        FallRule(min_pelvis_height=-0.1)
