"""The scripted demonstrator: reach -> main action -> withdraw, varied per demonstration.

A plan is a list of hand waypoints (arrival time [s], position [m], orientation w, x, y, z) joined
by minimum-jerk segments, each with an optional sideways bump ``b sin(pi s)`` that bends the path;
grasp windows during which the held object is welded to the hand; and for pouring an emission
window during which particles leave the spout. Variation per demonstration: object placement
(:func:`core.sim.kitchen.sample_layout`), overall speed (x0.7 .. x1.3, i.e. +-30 %), path shape
(random bumps and approach heights), pauses (dwell before grasping and after releasing) and
hesitations (an occasional stop, or a short step back, half way through the reach).

Action names (three per task, the thesis's reach / main action / withdraw):

====== ============================
task   actions
====== ============================
milk   reach, pour, withdraw
cereal reach, pour, withdraw
box    reach, open, withdraw
bottle reach, unscrew, withdraw
peg    reach, insert, withdraw
====== ============================

Ground-truth segments: ``reach`` ends shortly (0.1-0.3 s) after the first grasp, ``withdraw``
starts shortly (0.1-0.3 s) before the last release, the main action lies between.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidParameter
from core.sim.kitchen import KitchenScene, Layout, kinect_noise

__all__ = [
    "ACTIONS",
    "Waypoint",
    "DemoPlan",
    "DemoClip",
    "plan_demo",
    "hand_pose",
    "record_demo",
    "min_jerk",
]

ACTIONS: dict[str, tuple[str, str, str]] = {
    "milk": ("reach", "pour", "withdraw"),
    "cereal": ("reach", "pour", "withdraw"),
    "box": ("reach", "open", "withdraw"),
    "bottle": ("reach", "unscrew", "withdraw"),
    "peg": ("reach", "insert", "withdraw"),
}
PHYSICS_HZ = 600
TRAJ_HZ = 100
FPS = 30
FINGERTIP = 0.1235 + 0.0008  # [m] hand origin above the top it touches (top grasp)
PALM = 0.011 + 0.0008  # [m] palm centre off the side it touches (side grasp)
# Hand orientations as rotation matrices (columns: palm normal, across palm, fingers).
R_SIDE = np.array([[-1.0, 0, 0], [0, 0, -1], [0, -1, 0]])  # palm to -x, fingers to the camera
R_TOP = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])  # fingers down


@dataclass(frozen=True)
class Waypoint:
    """The hand arrives at ``pos`` (3,) [m] with ``quat`` (4,) at time ``t`` [s].

    ``bump`` (3,) [m] bends the segment that ends here: offset ``bump * sin(pi s)``.
    """

    t: float
    pos: NDArray[np.float64]
    quat: NDArray[np.float64]
    bump: NDArray[np.float64]


@dataclass(frozen=True)
class DemoPlan:
    """A scripted demonstration.

    Attributes:
        task: task name.
        obj: the grasped object.
        waypoints: hand waypoints, increasing in time, the first at t = 0.
        grasps: (t_on, t_off) [s] windows in which ``obj`` is welded to the hand.
        emit: (t_on, t_off) [s] particle emission window, or None.
        segments: ((action, t_start, t_end), ...) [s], contiguous, covering [0, duration).
        duration: length of the demonstration [s].
        speed: the speed factor drawn (1 = nominal; durations are divided by it).
    """

    task: str
    obj: str
    waypoints: tuple[Waypoint, ...]
    grasps: tuple[tuple[float, float], ...]
    emit: tuple[float, float] | None
    segments: tuple[tuple[str, float, float], ...]
    duration: float
    speed: float


@dataclass(frozen=True)
class DemoClip:
    """What the sensors saw during one demonstration.

    Attributes:
        rgb: (T, H, W, 3) uint8 frames at 30 Hz.
        depth: (T, H, W) float32 [m], Kinect-like noise, 0 = no measurement.
        t: (N,) [s] motion-capture sample times at 100 Hz (frame k is at k / 30 s).
        hand: (N, 3) [m] hand (palm centre marker) positions.
        contacts: (T, Q) uint8 ground-truth contacts of the group pairs.
        contact_pairs: (Q, 2) group names.
        object_position: (3,) [m] initial position of the grasped object.
        segments: ((action, start, end), ...) in frames, half-open, covering [0, T).
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    t: NDArray[np.float64]
    hand: NDArray[np.float64]
    contacts: NDArray[np.uint8]
    contact_pairs: NDArray[np.str_]
    object_position: NDArray[np.float64]
    segments: tuple[tuple[str, int, int], ...]


# ----------------------------------------------------------------------------- geometry


def _quat(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) to quaternion w, x, y, z."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(r, dtype=np.float64).ravel())
    return q


def _rz(a: float) -> NDArray[np.float64]:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def _ry(a: float) -> NDArray[np.float64]:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def _slerp(q0: NDArray, q1: NDArray, s: float) -> NDArray[np.float64]:
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    th = math.acos(d)
    return (math.sin((1 - s) * th) * q0 + math.sin(s * th) * q1) / math.sin(th)


def min_jerk(tau: float) -> float:
    """Minimum-jerk progress s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 for tau in [0, 1]."""
    tau = min(max(tau, 0.0), 1.0)
    return tau**3 * (10 - 15 * tau + 6 * tau * tau)


def hand_pose(plan: DemoPlan, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Hand position (3,) [m] and quaternion (4,) at time t [s] (held at the ends)."""
    wps = plan.waypoints
    if t <= wps[0].t:
        return wps[0].pos.copy(), wps[0].quat.copy()
    for a, b in zip(wps, wps[1:], strict=False):
        if t < b.t:
            s = min_jerk((t - a.t) / (b.t - a.t))
            pos = a.pos + (b.pos - a.pos) * s + b.bump * math.sin(math.pi * s)
            return pos, _slerp(a.quat, b.quat, s)
    return wps[-1].pos.copy(), wps[-1].quat.copy()


# ----------------------------------------------------------------------------- planning


class _Builder:
    """Accumulates waypoints; durations are nominal seconds divided by the speed factor."""

    def __init__(self, pos: NDArray, rot: NDArray, speed: float) -> None:
        self.speed = speed
        self.wps = [Waypoint(0.0, np.asarray(pos, float), _quat(rot), np.zeros(3))]

    @property
    def t(self) -> float:
        return self.wps[-1].t

    @property
    def pos(self) -> NDArray[np.float64]:
        return self.wps[-1].pos

    def move(self, pos: NDArray, rot: NDArray | None = None, dur: float | None = None,
             bump: NDArray | None = None) -> float:
        pos = np.asarray(pos, float)
        if dur is None:
            dur = 0.3 + float(np.linalg.norm(pos - self.pos)) / 0.8
        quat = self.wps[-1].quat if rot is None else _quat(rot)
        b = np.zeros(3) if bump is None else np.asarray(bump, float)
        self.wps.append(Waypoint(self.t + dur / self.speed, pos, quat, b))
        return self.t

    def wait(self, dur: float) -> float:
        if dur > 1e-6:
            last = self.wps[-1]
            self.wps.append(Waypoint(self.t + dur, last.pos.copy(), last.quat.copy(), np.zeros(3)))
        return self.t


def _reach(b: _Builder, pre: NDArray, grasp: NDArray, rot: NDArray,
           rng: np.random.Generator) -> float:
    """Start out of view, bend, maybe hesitate, approach and stop on the object."""
    bump = np.array([rng.uniform(-0.03, 0.03), rng.uniform(-0.08, 0.08), rng.uniform(0.0, 0.12)])
    if rng.random() < 0.4:  # hesitation half way: stop (and sometimes step back)
        mid = b.pos + rng.uniform(0.45, 0.7) * (pre - b.pos)
        b.move(mid, _rz(rng.uniform(-0.3, 0.3)) @ rot, bump=bump * 0.5)
        b.wait(rng.uniform(0.15, 0.5))
        if rng.random() < 0.5:
            b.move(mid + (b.wps[0].pos - mid) * 0.12, dur=0.35)
        b.move(pre, rot)
    else:
        b.move(pre, rot, bump=bump)
    b.wait(rng.uniform(0.0, 0.35))
    return b.move(grasp, rot, dur=rng.uniform(0.3, 0.5))


def _withdraw(b: _Builder, retreat: NDArray, rng: np.random.Generator) -> float:
    b.wait(rng.uniform(0.0, 0.3))
    b.move(b.pos + retreat, dur=rng.uniform(0.4, 0.6))
    end = np.array([rng.uniform(0.62, 0.7), rng.uniform(0.25, 0.45), rng.uniform(0.35, 0.5)])
    b.move(end, _rz(rng.uniform(-0.3, 0.3)) @ R_SIDE,
           bump=np.array([0.0, rng.uniform(-0.06, 0.06), rng.uniform(0.0, 0.1)]))
    return b.wait(rng.uniform(0.2, 0.4))


def _start(rng: np.random.Generator) -> NDArray[np.float64]:
    return np.array([rng.uniform(0.7, 0.8), rng.uniform(0.2, 0.45), rng.uniform(0.3, 0.45)])


def _segments(task: str, g0: float, r1: float, end: float,
              rng: np.random.Generator) -> tuple[tuple[str, float, float], ...]:
    a = ACTIONS[task]
    e1, e2 = g0 + rng.uniform(0.1, 0.3), r1 - rng.uniform(0.1, 0.3)
    return ((a[0], 0.0, e1), (a[1], e1, e2), (a[2], e2, end))


def _plan_pour(layout: Layout, rng: np.random.Generator, speed: float) -> DemoPlan:
    box = "milkbox" if layout.task == "milk" else "cerealbox"
    hx, hz = (0.034, 0.095) if box == "milkbox" else (0.035, 0.10)
    x, y, _ = layout.objects[box]
    bx, by, _ = layout.objects["bowl"]
    dz = rng.uniform(-0.01, 0.03)  # grip height above the box centre
    grasp = np.array([x + hx + PALM, y, hz + dz])
    b = _Builder(_start(rng), _rz(0.4) @ R_SIDE, speed)
    g0 = _reach(b, grasp + [0.05, 0.0, 0.015], grasp, R_SIDE, rng)
    b.wait(rng.uniform(0.05, 0.2))
    lift = grasp + [0.0, 0.0, rng.uniform(0.08, 0.12)]
    b.move(lift)
    # Spout (top edge on the -x side) in the hand frame, from the grip geometry.
    spout_hand = R_SIDE.T @ (np.array([-(hx + PALM), 0.0, -dz]) + [-hx, 0.0, hz])
    angle = rng.uniform(1.75, 2.05)  # [rad] tilt about -y, the top towards the bowl
    r_pour = _ry(-angle) @ R_SIDE
    spout = np.array([bx + rng.uniform(-0.015, 0.015), by + rng.uniform(-0.015, 0.015),
                      rng.uniform(0.14, 0.17)])
    pour_pos = spout - r_pour @ spout_hand
    r_mid = _ry(-0.5) @ R_SIDE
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
    end = _withdraw(b, np.array([0.08, 0.0, 0.03]), rng)
    return DemoPlan(layout.task, box, tuple(b.wps), ((g0, r1),), (emit0, emit1),
                    _segments(layout.task, g0, r1, end, rng), end, speed)


def _plan_lid(layout: Layout, rng: np.random.Generator, speed: float) -> DemoPlan:
    x, y, yaw = layout.objects["chocobox"]
    rot = _rz(yaw) @ R_TOP
    grasp = np.array([x, y, 0.075 + FINGERTIP])
    b = _Builder(_start(rng), _rz(0.5) @ R_SIDE, speed)
    g0 = _reach(b, grasp + [0.0, 0.0, 0.05], grasp, rot, rng)
    b.wait(rng.uniform(0.05, 0.25))
    b.move(grasp + [rng.uniform(-0.01, 0.01), 0.0, rng.uniform(0.08, 0.12)])
    sign = rng.choice([-1.0, 1.0])
    side = np.array([x + sign * rng.uniform(0.2, 0.24), y + rng.uniform(-0.04, 0.04)])
    turn = _rz(rng.uniform(-0.4, 0.4)) @ rot
    b.move([side[0], side[1], 0.1 + FINGERTIP], turn, bump=np.array([0, 0, 0.04]))
    r1 = b.move([side[0], side[1], 0.014 + FINGERTIP], dur=rng.uniform(0.5, 0.8))
    end = _withdraw(b, np.array([0.0, 0.02, 0.1]), rng)
    return DemoPlan("box", "lid", tuple(b.wps), ((g0, r1),), None,
                    _segments("box", g0, r1, end, rng), end, speed)


def _plan_bottle(layout: Layout, rng: np.random.Generator, speed: float) -> DemoPlan:
    x, y, _ = layout.objects["bottle"]
    top = 0.215
    phi = rng.uniform(-0.3, 0.3)
    grasp = np.array([x - 0.004 * math.cos(phi), y - 0.004 * math.sin(phi), top + FINGERTIP])
    b = _Builder(_start(rng), _rz(0.5) @ R_SIDE, speed)
    g0 = _reach(b, grasp + [0.0, 0.0, 0.05], grasp, _rz(phi) @ R_TOP, rng)
    grasps = []
    on, rise = g0, 0.0
    for _ in range(int(rng.integers(2, 4))):  # turn, let go, turn back, grip again
        turn = rng.uniform(1.4, 2.0)
        rise += 0.0015
        b.move(grasp + [0, 0, rise], _rz(phi + turn) @ R_TOP, dur=rng.uniform(0.5, 0.8))
        grasps.append((on, b.t))
        b.move(grasp + [0, 0, rise + 0.012], dur=0.25)
        b.move(grasp + [0, 0, rise + 0.012], _rz(phi) @ R_TOP, dur=rng.uniform(0.4, 0.6))
        on = b.move(grasp + [0, 0, rise], dur=0.25)
    b.move(grasp + [0, 0, rise + rng.uniform(0.06, 0.09)], dur=rng.uniform(0.5, 0.7))
    aside = np.array([x + rng.uniform(0.1, 0.14), y + rng.uniform(-0.08, -0.04)])
    b.move([aside[0], aside[1], 0.07 + FINGERTIP], bump=np.array([0, 0, 0.03]))
    r1 = b.move([aside[0], aside[1], 0.015 + FINGERTIP], dur=rng.uniform(0.4, 0.6))
    grasps.append((on, r1))
    end = _withdraw(b, np.array([0.02, 0.02, 0.1]), rng)
    return DemoPlan("bottle", "cap", tuple(b.wps), tuple(grasps), None,
                    _segments("bottle", g0, r1, end, rng), end, speed)


def _plan_peg(layout: Layout, rng: np.random.Generator, speed: float) -> DemoPlan:
    x, y, yaw = layout.objects["peg"]
    hx, hy, _ = layout.objects["board"]
    grasp = np.array([x, y, 0.1 + FINGERTIP])
    rot = _rz(yaw) @ R_TOP
    b = _Builder(_start(rng), _rz(0.5) @ R_SIDE, speed)
    g0 = _reach(b, grasp + [0.0, 0.0, 0.05], grasp, rot, rng)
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
    end = _withdraw(b, np.array([0.0, 0.02, 0.1]), rng)
    return DemoPlan("peg", "peg", tuple(b.wps), ((g0, r1),), None,
                    _segments("peg", g0, r1, end, rng), end, speed)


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


# ----------------------------------------------------------------------------- recording


def _grasp_state(plan: DemoPlan, t: float) -> bool:
    return any(a <= t < b for a, b in plan.grasps)


def _emit_count(plan: DemoPlan, t: float, n: int) -> int:
    if plan.emit is None or t < plan.emit[0]:
        return 0
    a, b = plan.emit
    return int(min(1.0, (t - a) / (b - a)) * n)


def _spout(scene: KitchenScene, task: str) -> tuple[NDArray, NDArray]:
    box = "milkbox" if task == "milk" else "cerealbox"
    hx, hz = (0.034, 0.095) if task == "milk" else (0.035, 0.10)
    pos, rot = scene.body_pose(box)
    return pos + rot @ np.array([-hx - 0.011, 0.0, hz - 0.006]), rot @ np.array([-1.0, 0.0, 0.0])


def record_demo(scene: KitchenScene, plan: DemoPlan, rng: np.random.Generator,
                mocap_noise: float = 0.0004) -> DemoClip:
    """Run the plan in the scene: physics at 600 Hz, motion capture at 100 Hz, RGB-D at 30 Hz.

    Args:
        scene: a fresh scene of the plan's layout.
        plan: the demonstration.
        rng: noise of the depth camera, the motion capture and the particles.
        mocap_noise: standard deviation of the motion-capture position noise [m].

    Returns:
        The recorded clip; frame k is at time k / 30 s, sample n at n / 100 s.
    """
    n_frames = int(math.floor(plan.duration * FPS)) + 1
    n_steps = (n_frames - 1) * (PHYSICS_HZ // FPS)
    groups = scene.group_names
    iu = np.triu_indices(len(groups), 1)
    rgb, depth, contacts, hand = [], [], [], []
    held, emitted = False, 0
    scene.set_hand(*hand_pose(plan, 0.0))
    scene.step(PHYSICS_HZ // 5)  # let the objects settle on the table (0.2 s)
    obj_pos = scene.body_pose(plan.obj)[0]
    for step in range(n_steps + 1):
        t = step / PHYSICS_HZ
        pos, quat = hand_pose(plan, t)
        scene.set_hand(pos, quat)
        want = _grasp_state(plan, t)
        if want and not held:
            scene.grasp(plan.obj)
        elif held and not want:
            scene.release()
        held = want
        emitted = _emit(scene, plan, t, emitted, rng)
        if step % (PHYSICS_HZ // TRAJ_HZ) == 0:
            hand.append(pos + rng.normal(0.0, mocap_noise, 3))
        if step % (PHYSICS_HZ // FPS) == 0:
            mujoco_forward(scene)
            c, d = scene.render_rgbd()
            rgb.append(c)
            depth.append(kinect_noise(d, rng))
            contacts.append(scene.contact_matrix()[iu])
        if step < n_steps:
            scene.step(1)
    t_traj = np.arange(len(hand)) / TRAJ_HZ
    pairs = np.array([[groups[i], groups[j]] for i, j in zip(*iu, strict=True)])
    segs = _frame_segments(plan, n_frames)
    return DemoClip(np.stack(rgb), np.stack(depth), t_traj, np.asarray(hand),
                    np.asarray(contacts, dtype=np.uint8), pairs, obj_pos, segs)


def mujoco_forward(scene: KitchenScene) -> None:
    """Recompute positions and contacts for the current state (before sensing)."""
    mujoco.mj_forward(scene.model, scene.data)


def _emit(scene: KitchenScene, plan: DemoPlan, t: float, emitted: int,
          rng: np.random.Generator) -> int:
    target = _emit_count(plan, t, scene.layout.n_particles)
    while emitted < target:
        at, out = _spout(scene, plan.task)
        scene.emit(at, 0.25 * out + np.array([0.0, 0.0, -0.1]), rng)
        emitted += 1
    return emitted


def _frame_segments(plan: DemoPlan, n_frames: int) -> tuple[tuple[str, int, int], ...]:
    bounds = [0] + [int(round(e * FPS)) for _, _, e in plan.segments[:-1]] + [n_frames]
    return tuple((a, bounds[i], bounds[i + 1]) for i, (a, _, _) in enumerate(plan.segments))
