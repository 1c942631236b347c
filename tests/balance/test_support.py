"""Changing support: the plan from a person's feet, and the controller's lifts and landings."""

import numpy as np
import pinocchio as pin
import pytest

from core.balance import inside_polygon
from core.balance.controller import BalanceController, Support
from core.balance.support import DOUBLE, LEFT, RIGHT, SupportLimits, lifted_feet, support_plan
from core.sim.humanoid import Humanoid

RATE = 120.0


def _ankles(t):
    """Left foot planted; the right lifts 0.1 m at t in [1, 2) s and lands 0.2 m ahead."""
    left = np.tile([0.0, 0.1, 0.08], (len(t), 1))
    swing = np.clip(t - 1.0, 0.0, 1.0)
    right = np.stack([0.2 * swing, np.full(len(t), -0.1),
                      0.08 + 0.1 * np.sin(np.pi * swing)], axis=1)
    return np.stack([left, right], axis=1)


def test_a_lifted_foot_is_found_from_its_height_and_speed():
    t = np.arange(0, 3.0, 1 / 60)
    ankles = _ankles(t)
    lifted = lifted_feet(ankles, 60.0, SupportLimits(cutoff=100.0))  # no filter: exact
    assert not lifted[:, 0].any()
    rise = ankles[:, 1, 2] - 0.08
    speed = np.linalg.norm(np.gradient(ankles[:, 1], 1 / 60, axis=0), axis=1)
    expected = (rise > 0.05) | ((rise > 0.05 / 3) & (speed > 0.4))
    np.testing.assert_array_equal(lifted[:, 1], expected)
    hips = np.tile([[0.0, 0.09, 0.9], [0.0, -0.09, 0.9]], (len(t), 1, 1))
    plan = support_plan(ankles, hips, 60.0, 30.0, scale=0.7)
    assert plan.changes == 1 and set(np.unique(plan.phase)) == {DOUBLE, LEFT}
    landed = plan.swing[-1]  # double support again: the left foot relative to the right one
    np.testing.assert_allclose(landed[:2], [-0.7 * 0.2, 0.16], atol=1e-9)  # width clamped
    assert RIGHT not in plan.phase
    jitter = ankles[:, :1] * 0 + np.random.default_rng(0).normal(0, 0.01, (len(t), 1, 3))
    noisy = np.concatenate([ankles[:, :1] + jitter, ankles[:, 1:]], axis=1)
    assert not lifted_feet(noisy, 60.0)[:, 0].any()  # a tracker's 1 cm jitter lifts nothing


@pytest.fixture(scope="module")
def h():
    return Humanoid()


def _run(h, supports):
    qpos0 = h.standing_qpos(h.stance_joints())
    c = BalanceController(h, qpos0)
    q = h.stance_joints()
    log = []
    for s in supports:
        c.step(q, np.zeros(23), 1 / RATE, s)
        com = pin.centerOfMass(c.model, c.data, c.q)[:2]
        rel = c.data.oMf[c.primary].actInv(c.data.oMf[c.secondary]).translation
        log.append((c.phase, com, rel.copy(), c.sole_polygon(LEFT)))
    return log


def test_the_cog_is_over_the_stance_foot_before_the_other_lifts(h):
    target = np.array([0.1, -0.236, 0.05])
    supports = ([Support(DOUBLE, LEFT, target)] * 120 + [Support(LEFT, LEFT, target)] * 120
                + [Support(DOUBLE, DOUBLE, target)] * 60)
    log = _run(h, supports)
    phases = np.array([p for p, *_ in log])
    first = int(np.flatnonzero(phases == LEFT)[0])
    _, com, _, left_sole = log[first]
    assert inside_polygon(com[None], left_sole)[0]
    assert not inside_polygon(log[0][1][None], left_sole)[0]  # it had to move there
    _, _, rel, _ = log[int(np.flatnonzero(phases == LEFT)[-1])]
    np.testing.assert_allclose(rel, target, atol=0.01)  # the swing foot reached its place
    assert phases[-1] == DOUBLE
    assert abs(log[-1][2][2]) < 0.005  # set down level with the stance foot


def test_no_foot_lifts_while_the_cog_is_not_over_the_stance_foot(h):
    target = np.array([0.0, -0.236, 0.05])
    log = _run(h, [Support(LEFT, DOUBLE, target)] * 120)  # never asked to shift the CoG
    assert all(p == DOUBLE for p, *_ in log)
