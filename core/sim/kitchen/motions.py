"""The scripted demonstrator's task motions: pour, open the lid, unscrew the cap, insert the peg.

Variation per demonstration: object placement (:func:`core.sim.kitchen.layout.sample_layout`),
overall speed (x0.7 .. x1.3, i.e. +-30 %), path shape (random bumps and approach heights), pauses
(dwell before grasping and after releasing) and hesitations (an occasional stop, or a short step
back, half way through the reach).
"""

from __future__ import annotations

import math

import numpy as np

from core.errors import InvalidParameter
from core.sim.kitchen.hand import FINGERTIP, PALM, R_SIDE, R_TOP, rot_y, rot_z
from core.sim.kitchen.layout import Layout
from core.sim.kitchen.plan import (
    DemoPlan,
    PlanBuilder,
    action_segments,
    reach,
    start_position,
    withdraw,
)

__all__ = ["plan_demo"]


def _plan_pour(layout: Layout, rng: np.random.Generator, speed: float) -> DemoPlan:
    box = "milkbox" if layout.task == "milk" else "cerealbox"
    hx, hz = (0.034, 0.095) if box == "milkbox" else (0.035, 0.10)
    x, y, _ = layout.objects[box]
    bx, by, _ = layout.objects["bowl"]
    dz = rng.uniform(-0.01, 0.03)  # grip height above the box centre
    grasp = np.array([x + hx + PALM, y, hz + dz])
    b = PlanBuilder(start_position(rng), rot_z(0.4) @ R_SIDE, speed)
    g0 = reach(b, grasp + [0.05, 0.0, 0.015], grasp, R_SIDE, rng)
    b.wait(rng.uniform(0.05, 0.2))
    lift = grasp + [0.0, 0.0, rng.uniform(0.08, 0.12)]
    b.move(lift)
    # Spout (top edge on the -x side) in the hand frame, from the grip geometry.
    spout_hand = R_SIDE.T @ (np.array([-(hx + PALM), 0.0, -dz]) + [-hx, 0.0, hz])
    angle = rng.uniform(1.75, 2.05)  # [rad] tilt about -y, the top towards the bowl
    r_pour = rot_y(-angle) @ R_SIDE
    spout = np.array([bx + rng.uniform(-0.015, 0.015), by + rng.uniform(-0.015, 0.015),
                      rng.uniform(0.14, 0.17)])
    pour_pos = spout - r_pour @ spout_hand
    r_mid = rot_y(-0.5) @ R_SIDE
    b.move(pour_pos + [0.05, 0.0, 0.08], r_mid, bump=np.array([0, 0, rng.uniform(0.0, 0.05)]))
    t_tilt0 = b.t
    b.move(pour_pos, r_pour, dur=rng.uniform(0.6, 0.9))
    emit0 = t_tilt0 + 0.6 * (b.t - t_tilt0)
    b.wait(rng.uniform(0.7, 1.3))
    emit1 = b.t + 0.05
    b.move(pour_pos + [0.05, 0.0, 0.08], r_mid, dur=rng.uniform(0.5, 0.8))
    place = grasp + [rng.uniform(-0.02, 0.02), rng.uniform(-0.02, 0.02), 0.0]
    b.move(place + [0.0, 0.0, 0.06], R_SIDE)
    r1 = b.move(place, dur=rng.uniform(0.4, 0.6))
    end = withdraw(b, np.array([0.08, 0.0, 0.03]), rng)
    return DemoPlan(layout.task, box, tuple(b.wps), ((g0, r1),), (emit0, emit1),
                    action_segments(layout.task, g0, r1, end, rng), end, speed)


def _plan_lid(layout: Layout, rng: np.random.Generator, speed: float) -> DemoPlan:
    x, y, yaw = layout.objects["chocobox"]
    rot = rot_z(yaw) @ R_TOP
    grasp = np.array([x, y, 0.075 + FINGERTIP])
    b = PlanBuilder(start_position(rng), rot_z(0.5) @ R_SIDE, speed)
    g0 = reach(b, grasp + [0.0, 0.0, 0.05], grasp, rot, rng)
    b.wait(rng.uniform(0.05, 0.25))
    b.move(grasp + [rng.uniform(-0.01, 0.01), 0.0, rng.uniform(0.08, 0.12)])
    sign = rng.choice([-1.0, 1.0])
    side = np.array([x + sign * rng.uniform(0.2, 0.24), y + rng.uniform(-0.04, 0.04)])
    turn = rot_z(rng.uniform(-0.4, 0.4)) @ rot
    b.move([side[0], side[1], 0.1 + FINGERTIP], turn, bump=np.array([0, 0, 0.04]))
    r1 = b.move([side[0], side[1], 0.014 + FINGERTIP], dur=rng.uniform(0.5, 0.8))
    end = withdraw(b, np.array([0.0, 0.02, 0.1]), rng)
    return DemoPlan("box", "lid", tuple(b.wps), ((g0, r1),), None,
                    action_segments("box", g0, r1, end, rng), end, speed)


def _plan_bottle(layout: Layout, rng: np.random.Generator, speed: float) -> DemoPlan:
    x, y, _ = layout.objects["bottle"]
    top = 0.215
    phi = rng.uniform(-0.3, 0.3)
    grasp = np.array([x - 0.004 * math.cos(phi), y - 0.004 * math.sin(phi), top + FINGERTIP])
    b = PlanBuilder(start_position(rng), rot_z(0.5) @ R_SIDE, speed)
    g0 = reach(b, grasp + [0.0, 0.0, 0.05], grasp, rot_z(phi) @ R_TOP, rng)
    grasps = []
    on, rise = g0, 0.0
    for _ in range(int(rng.integers(2, 4))):  # turn, let go, turn back, grip again
        turn = rng.uniform(1.4, 2.0)
        rise += 0.0015
        b.move(grasp + [0, 0, rise], rot_z(phi + turn) @ R_TOP, dur=rng.uniform(0.5, 0.8))
        grasps.append((on, b.t))
        b.move(grasp + [0, 0, rise + 0.012], dur=0.25)
        b.move(grasp + [0, 0, rise + 0.012], rot_z(phi) @ R_TOP, dur=rng.uniform(0.4, 0.6))
        on = b.move(grasp + [0, 0, rise], dur=0.25)
    b.move(grasp + [0, 0, rise + rng.uniform(0.06, 0.09)], dur=rng.uniform(0.5, 0.7))
    aside = np.array([x + rng.uniform(0.1, 0.14), y + rng.uniform(-0.08, -0.04)])
    b.move([aside[0], aside[1], 0.07 + FINGERTIP], bump=np.array([0, 0, 0.03]))
    r1 = b.move([aside[0], aside[1], 0.015 + FINGERTIP], dur=rng.uniform(0.4, 0.6))
    grasps.append((on, r1))
    end = withdraw(b, np.array([0.02, 0.02, 0.1]), rng)
    return DemoPlan("bottle", "cap", tuple(b.wps), tuple(grasps), None,
                    action_segments("bottle", g0, r1, end, rng), end, speed)


def _plan_peg(layout: Layout, rng: np.random.Generator, speed: float) -> DemoPlan:
    x, y, yaw = layout.objects["peg"]
    hx, hy, _ = layout.objects["board"]
    grasp = np.array([x, y, 0.1 + FINGERTIP])
    rot = rot_z(yaw) @ R_TOP
    b = PlanBuilder(start_position(rng), rot_z(0.5) @ R_SIDE, speed)
    g0 = reach(b, grasp + [0.0, 0.0, 0.05], grasp, rot, rng)
    b.wait(rng.uniform(0.05, 0.25))
    b.move(grasp + [0, 0, rng.uniform(0.1, 0.13)])
    above = np.array([hx, hy, 0.16 + FINGERTIP])
    b.move(above + [rng.uniform(-0.01, 0.01), rng.uniform(-0.01, 0.01), 0.0], R_TOP,
           bump=np.array([0, 0, rng.uniform(0.0, 0.05)]))
    b.move(above, dur=rng.uniform(0.3, 0.5))
    b.wait(rng.uniform(0.0, 0.3))
    b.move([hx, hy, 0.065 + FINGERTIP], dur=rng.uniform(0.5, 0.8))  # peg bottom at the rim
    b.wait(rng.uniform(0.0, 0.4))
    r1 = b.move([hx, hy, 0.1015 + FINGERTIP], dur=rng.uniform(0.6, 1.0))
    r1 = b.move([hx, hy, 0.1010 + FINGERTIP], dur=0.1)
    end = withdraw(b, np.array([0.0, 0.02, 0.1]), rng)
    return DemoPlan("peg", "peg", tuple(b.wps), ((g0, r1),), None,
                    action_segments("peg", g0, r1, end, rng), end, speed)


def plan_demo(layout: Layout, rng: np.random.Generator) -> DemoPlan:
    """Script one demonstration of ``layout.task`` with random speed, path, pauses.

    Raises:
        InvalidParameter: unknown task.
    """
    speed = float(rng.uniform(0.7, 1.3))
    planners = {"milk": _plan_pour, "cereal": _plan_pour, "box": _plan_lid,
                "bottle": _plan_bottle, "peg": _plan_peg}
    if layout.task not in planners:
        raise InvalidParameter(f"task {layout.task!r} is unknown; tasks: {sorted(planners)}")
    return planners[layout.task](layout, rng, speed)
