"""A MuJoCo kitchen table with the objects of the five kitchen tasks (thesis 4.1).

Frame: world z up, table top at z = 0, the camera in front of the table (negative y) looking at
it, the demonstrator behind and to the right (positive x and y). Lengths in metres.

Scenes are built per demonstration from a :class:`Layout` (object placement varies), so the
MJCF is a string assembled here; only the objects of one task (plus clutter for ``peg``) are in
a scene, as in the thesis's recordings. The demonstrator's hand is a mocap body (palm, four
fingers, thumb, forearm); grasping switches on a weld equality between the hand and the object
with the relative pose of the moment, releasing switches it off. Liquid (milk) and cereal are
small free bodies, parked out of sight and released from the box's spout while it is tilted.

The camera renders RGB and depth (distance along the optical axis) with a Kinect-like noise
model (:func:`kinect_noise`), at 320x240 by default, framed so that the workspace fills the image.

Ground-truth contacts (:meth:`KitchenScene.contact_matrix`) are MuJoCo's, plus the hand's
near-contacts (it is kinematic) and the bottle cap's thread: MuJoCo has no threads, so a cap that
rises by the pitch while it is turned is still counted as touching the bottle.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

# Offscreen rendering on the CPU; only effective when this module is the first to import mujoco
# (the CLI and server should set MUJOCO_GL=egl themselves).
os.environ.setdefault("MUJOCO_GL", "egl")

import cv2  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from core.errors import InvalidParameter, NotFound  # noqa: E402
from core.io import KITCHEN_TASKS, CameraIntrinsics  # noqa: E402

__all__ = [
    "CAMERA_FOVY_DEG",
    "CAMERA_POS",
    "CAMERA_TARGET",
    "HAND_GEOMS",
    "Layout",
    "KitchenScene",
    "sample_layout",
    "kitchen_xml",
    "kinect_noise",
]

CAMERA_POS = np.array([0.0, -0.68, 0.56])  # [m]
CAMERA_TARGET = np.array([0.0, 0.05, 0.02])  # [m]
# [deg] vertical field of view: the objects' placement ranges and the hand's reach fill the
# 320x240 image. With a Kinect's 45 deg from 0.9 m, the table covered a third of it, and the cap,
# the milk drops and the peg were a few pixels wide (vision recall on the development clips,
# seed 0, with the vision parameters of kitchen-3: 0.68 at 45 deg, 0.82 at 32 deg with the cap's
# thread below).
CAMERA_FOVY_DEG = 32.0
PARK_X = 20.0  # [m] parked particles live far outside the view
NECK_TOP = 0.20  # [m] height of the bottle's neck top (the cap's seat)
THREAD_ENGAGEMENT = 0.006  # [m] a cap this far above its seat is still on the thread
NECK_RADIUS = 0.016  # [m]
CAP_HALF_HEIGHT = 0.0075  # [m]
SKIN = "0.86 0.66 0.55 1"
HAND_GEOMS = ("palm", "finger0", "finger1", "finger2", "finger3", "thumb", "forearm")
TASK_OBJECTS: dict[str, tuple[str, ...]] = {
    "milk": ("milkbox", "bowl", "milk"),
    "cereal": ("cerealbox", "bowl", "cereal"),
    "box": ("chocobox", "lid"),
    "bottle": ("bottle", "cap"),
    "peg": ("peg", "board"),
}


@dataclass(frozen=True)
class Layout:
    """Where the objects of one task stand on the table (x, y) [m], yaw [rad], and extras.

    Attributes:
        task: task name.
        objects: ``{object: (x, y, yaw)}`` for the task's objects.
        clutter: ``[(kind, x, y, yaw, colour_index)]`` of static clutter (peg task).
        n_particles: number of milk or cereal particles (0 for other tasks).
    """

    task: str
    objects: dict[str, tuple[float, float, float]]
    clutter: tuple[tuple[str, float, float, float, int], ...] = ()
    n_particles: int = 0


def _jitter(rng: np.random.Generator, scale: float) -> float:
    return float(rng.uniform(-scale, scale))


def sample_layout(task: str, rng: np.random.Generator) -> Layout:
    """Random object placement for ``task`` (a few centimetres of variation per object).

    Raises:
        InvalidParameter: unknown task.
    """
    _check_task(task)
    j = lambda s: _jitter(rng, s)  # noqa: E731
    if task in ("milk", "cereal"):
        objs = {
            f"{'milk' if task == 'milk' else 'cereal'}box": (0.12 + j(0.04), 0.02 + j(0.04), 0.0),
            "bowl": (-0.12 + j(0.04), 0.0 + j(0.04), 0.0),
        }
        n = 70 if task == "milk" else 45
        return Layout(task, objs, (), n)
    if task == "box":
        return Layout(task, {"chocobox": (0.0 + j(0.05), 0.02 + j(0.04), j(0.3))})
    if task == "bottle":
        return Layout(task, {"bottle": (0.02 + j(0.05), 0.02 + j(0.04), 0.0)})
    objs = {"peg": (0.15 + j(0.04), -0.02 + j(0.04), j(0.3)),
            "board": (-0.08 + j(0.04), 0.04 + j(0.03), 0.0)}
    return Layout(task, objs, _sample_clutter(rng), 0)


def _sample_clutter(rng: np.random.Generator) -> tuple[tuple[str, float, float, float, int], ...]:
    kinds = ("cable", "cable", "screwdriver", "wrench", "pliers")
    spots = [(-0.3, -0.12), (0.32, 0.16), (-0.28, 0.2), (0.3, -0.16), (0.05, 0.24)]
    order = rng.permutation(len(spots))
    out = []
    for kind, idx in zip(kinds, order, strict=True):
        x, y = spots[idx]
        out.append((kind, x + _jitter(rng, 0.03), y + _jitter(rng, 0.02), _jitter(rng, math.pi),
                    int(rng.integers(0, 4))))
    return tuple(out)


def _check_task(task: str) -> None:
    if task not in KITCHEN_TASKS:
        raise InvalidParameter(f"task {task!r} is unknown; kitchen tasks: {KITCHEN_TASKS}")


# ----------------------------------------------------------------------------- MJCF


def _v(*xs: float) -> str:
    return " ".join(f"{x:.5g}" for x in xs)


def _yaw_quat(yaw: float) -> str:
    return _v(math.cos(yaw / 2), 0, 0, math.sin(yaw / 2))


def _hand_xml() -> str:
    fingers = "".join(
        f'<geom name="finger{i}" type="capsule" fromto="0.004 {y:.3f} 0.05 0.004 {y:.3f} 0.115" '
        f'size="0.0085" rgba="{SKIN}"/>'
        for i, y in enumerate((-0.03, -0.01, 0.01, 0.03))
    )
    return (
        '<body name="hand" mocap="true" pos="0.8 0.3 0.35">'
        f'<geom name="palm" type="box" size="0.011 0.041 0.05" rgba="{SKIN}"/>{fingers}'
        f'<geom name="thumb" type="capsule" fromto="0.004 -0.042 -0.01 0.004 -0.064 0.03" '
        f'size="0.009" rgba="{SKIN}"/>'
        '<geom name="forearm" type="capsule" fromto="-0.01 0 -0.06 -0.03 0 -0.42" size="0.03" '
        'rgba="0.25 0.35 0.6 1"/>'
        "</body>"
    )


def _free_box(name: str, x: float, y: float, yaw: float, half: tuple, rgba: str, mass: float,
              z0: float = 0.0) -> str:
    return (
        f'<body name="{name}" pos="{_v(x, y, z0 + half[2] + 0.0005)}" quat="{_yaw_quat(yaw)}">'
        f'<freejoint/><geom name="{name}" type="box" size="{_v(*half)}" rgba="{rgba}" '
        f'mass="{mass}"/></body>'
    )


def _bowl_xml(x: float, y: float) -> str:
    walls = []
    r, n = 0.072, 16
    for i in range(n):
        a = 2 * math.pi * i / n
        walls.append(
            f'<geom type="box" pos="{_v(r * math.cos(a), r * math.sin(a), 0.03)}" '
            f'size="0.005 {r * math.tan(math.pi / n) + 0.001:.4f} 0.027" '
            f'quat="{_yaw_quat(a)}" rgba="0.2 0.45 0.8 1"/>'
        )
    return (
        f'<body name="bowl" pos="{_v(x, y, 0)}"><geom name="bowl" type="cylinder" '
        f'pos="0 0 0.004" size="{r} 0.004" rgba="0.2 0.45 0.8 1"/>{"".join(walls)}</body>'
    )


def _particles_xml(kind: str, n: int) -> str:
    out = []
    for i in range(n):
        if kind == "milk":
            geom = 'type="sphere" size="0.0065" rgba="0.97 0.97 0.95 1" mass="0.002"'
        else:
            shade = 0.75 + 0.25 * ((i * 37) % 11) / 10.0
            rgba = _v(0.78 * shade, 0.52 * shade, 0.22 * shade, 1)
            geom = f'type="ellipsoid" size="0.009 0.007 0.004" rgba="{rgba}" mass="0.001"'
        out.append(
            f'<body name="{kind}{i}" pos="{_v(PARK_X + 0.05 * i, 0, 0.2)}"><freejoint/>'
            f'<geom name="{kind}{i}" {geom}/></body>'
        )
    return "".join(out)


def _board_xml(x: float, y: float) -> str:
    h, s, wall = 0.019, 0.09, 0.036  # hole half-size, board half-size, height
    w = (s - h) / 2
    parts = [(0, h + w, s, w), (0, -h - w, s, w), (h + w, 0, w, h), (-h - w, 0, w, h)]
    geoms = "".join(
        f'<geom type="box" pos="{_v(px, py, wall / 2)}" size="{_v(sx, sy, wall / 2)}" '
        f'rgba="0.3 0.32 0.36 1"/>'
        for px, py, sx, sy in parts
    )
    return f'<body name="board" pos="{_v(x, y, 0)}">{geoms}</body>'


CLUTTER_COLOURS = ("0.1 0.1 0.1 1", "0.7 0.1 0.1 1", "0.9 0.75 0.1 1", "0.15 0.5 0.2 1")


def _clutter_xml(items: tuple) -> str:
    out = []
    for k, (kind, x, y, yaw, ci) in enumerate(items):
        col = CLUTTER_COLOURS[ci]
        body = f'<body name="clutter{k}" pos="{_v(x, y, 0)}" quat="{_yaw_quat(yaw)}">'
        if kind == "cable":
            pts = [(0.035 * i - 0.12, 0.025 * math.sin(1.3 * i + k), 0.006) for i in range(8)]
            geoms = "".join(
                f'<geom type="capsule" fromto="{_v(*a, *b)}" size="0.006" rgba="{col}"/>'
                for a, b in zip(pts, pts[1:], strict=False)
            )
        elif kind == "screwdriver":
            geoms = (
                f'<geom type="capsule" fromto="-0.07 0 0.014 0 0 0.014" size="0.014" rgba="{col}"/>'
                '<geom type="capsule" fromto="0 0 0.014 0.09 0 0.014" size="0.003" '
                'rgba="0.7 0.7 0.72 1"/>'
            )
        elif kind == "wrench":
            geoms = ('<geom type="box" pos="0 0 0.004" size="0.08 0.012 0.004" '
                     'rgba="0.6 0.6 0.62 1"/>')
        else:
            geoms = (
                f'<geom type="box" pos="-0.04 0.012 0.008" size="0.04 0.007 0.008" rgba="{col}"/>'
                f'<geom type="box" pos="-0.04 -0.012 0.008" size="0.04 0.007 0.008" rgba="{col}"/>'
                '<geom type="box" pos="0.025 0 0.007" size="0.025 0.01 0.007" '
                'rgba="0.5 0.5 0.5 1"/>'
            )
        out.append(body + geoms + "</body>")
    return "".join(out)


def _task_bodies(layout: Layout) -> str:
    o = layout.objects
    if layout.task in ("milk", "cereal"):
        box = "milkbox" if layout.task == "milk" else "cerealbox"
        x, y, yaw = o[box]
        half, rgba = ((0.034, 0.034, 0.095), "0.92 0.92 0.98 1") if box == "milkbox" else (
            (0.035, 0.07, 0.10), "0.95 0.75 0.1 1")
        kind = "milk" if layout.task == "milk" else "cereal"
        return (_free_box(box, x, y, yaw, half, rgba, 0.3) + _bowl_xml(*o["bowl"][:2])
                + _particles_xml(kind, layout.n_particles))
    if layout.task == "box":
        x, y, yaw = o["chocobox"]
        return (
            f'<body name="chocobox" pos="{_v(x, y, 0.0305)}" quat="{_yaw_quat(yaw)}"><freejoint/>'
            '<geom name="chocobox" type="box" size="0.08 0.06 0.03" rgba="0.45 0.25 0.12 1" '
            'mass="1.0"/></body>'
            + _free_box("lid", x, y, yaw, (0.083, 0.063, 0.007), "0.85 0.1 0.15 1", 0.05, 0.061)
        )
    if layout.task == "bottle":
        x, y, _ = o["bottle"]
        return (
            f'<body name="bottle" pos="{_v(x, y, 0)}">'
            '<geom name="bottle" type="cylinder" pos="0 0 0.08" size="0.036 0.08" '
            'rgba="0.1 0.55 0.25 1"/>'
            f'<geom type="cylinder" pos="0 0 {NECK_TOP - 0.02}" size="{NECK_RADIUS} 0.02" '
            'rgba="0.1 0.55 0.25 1"/></body>'
            f'<body name="cap" pos="{_v(x, y, NECK_TOP + CAP_HALF_HEIGHT)}"><freejoint/>'
            f'<geom name="cap" type="cylinder" size="0.019 {CAP_HALF_HEIGHT}" '
            'rgba="0.95 0.95 0.2 1" '
            'mass="0.01"/></body>'
        )
    x, y, yaw = o["peg"]
    return (_free_box("peg", x, y, yaw, (0.015, 0.015, 0.05), "0.2 0.4 0.85 1", 0.05)
            + _board_xml(*o["board"][:2]) + _clutter_xml(layout.clutter))


def _camera_xml() -> str:
    fwd = CAMERA_TARGET - CAMERA_POS
    fwd = fwd / np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    return (f'<camera name="kinect" pos="{_v(*CAMERA_POS)}" xyaxes="{_v(*right, *up)}" '
            f'fovy="{CAMERA_FOVY_DEG}"/>')


def kitchen_xml(layout: Layout) -> str:
    """The MJCF of the kitchen table with the objects of ``layout`` and the demonstrator hand."""
    _check_task(layout.task)
    return f"""<mujoco model="kitchen-{layout.task}">
  <option timestep="{1 / 600:.8f}" gravity="0 0 -9.81" cone="elliptic" impratio="2"/>
  <visual><quality shadowsize="0" offsamples="0"/><global offwidth="640" offheight="480"/>
    <headlight ambient="0.45 0.45 0.45" diffuse="0.45 0.45 0.45"/></visual>
  <default><geom friction="1.0 0.01 0.001" condim="4" solref="0.005 1"/></default>
  <worldbody>
    <light pos="0.3 -0.4 1.6" dir="-0.2 0.3 -1" castshadow="false" diffuse="0.5 0.5 0.5"/>
    <geom name="floor" type="plane" pos="0 0 -0.75" size="3 3 0.1" rgba="0.35 0.35 0.38 1"/>
    <geom name="wall" type="box" pos="0 1.3 0.5" size="3 0.02 1.5" rgba="0.82 0.8 0.74 1"/>
    <geom name="table" type="box" pos="0 0 -0.02" size="0.6 0.4 0.02" rgba="0.62 0.48 0.33 1"/>
    {_camera_xml()}
    {_hand_xml()}
    {_task_bodies(layout)}
  </worldbody>
  <equality>{''.join(
      f'<weld name="grip_{o}" body1="hand" body2="{o}" active="false" solref="0.004 1"/>'
      for o in _graspable(layout.task))}</equality>
</mujoco>"""


def _graspable(task: str) -> tuple[str, ...]:
    return {"milk": ("milkbox",), "cereal": ("cerealbox",), "box": ("lid",),
            "bottle": ("cap",), "peg": ("peg",)}[task]


# ----------------------------------------------------------------------------- noise


def kinect_noise(depth: NDArray[np.float32], rng: np.random.Generator, block: int = 4,
                 max_range: float = 3.0) -> NDArray[np.float32]:
    """Kinect-like depth: axial noise, disparity quantisation and holes at depth edges.

    Axial noise sigma(z) = 1.2e-3 + 1.9e-3 (z - 0.4)^2 m (Nguyen, Izadi, Lovell 2012), spatially
    correlated in ``block`` x ``block`` pixel patches (the sensor matches 9x9 windows);
    quantisation of the disparity gives depth steps of 2.85e-3 z^2 m; pixels on a depth
    discontinuity (>3 cm within 3x3) drop out with probability 0.5; beyond ``max_range`` or
    closer than 0.4 m there is no measurement. Missing pixels are 0.

    Args:
        depth: clean depth (H, W) [m].
        rng: random generator.
        block: correlation patch size [px].
        max_range: farthest measured depth [m].

    Returns:
        Noisy depth (H, W) float32 [m], 0 where there is no measurement.
    """
    h, w = depth.shape
    z = depth.astype(np.float32)
    hb, wb = -(-h // block), -(-w // block)
    patch = rng.standard_normal((hb, wb)).astype(np.float32)
    noise = np.repeat(np.repeat(patch, block, 0), block, 1)[:h, :w]
    sigma = 1.2e-3 + 1.9e-3 * (z - 0.4) ** 2
    noisy = z + sigma * noise
    step = 2.85e-3 * noisy**2
    noisy = np.round(noisy / step) * step
    edge = cv2.morphologyEx(z, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8)) > 0.03
    drop = edge & (rng.random((h, w)) < 0.5)
    noisy[drop | (z > max_range) | (z < 0.4)] = 0.0
    return noisy.astype(np.float32)


# ----------------------------------------------------------------------------- scene


@dataclass
class _Emitter:
    body: str
    kind: str
    n_total: int
    next_index: int = 0
    parked: list[int] = field(default_factory=list)


class KitchenScene:
    """The simulated kitchen of one demonstration: model, data, camera and grasp switching.

    Args:
        layout: object placement.
        width: image width [px].
        height: image height [px].
    """

    def __init__(self, layout: Layout, width: int = 320, height: int = 240) -> None:
        self.layout = layout
        self.model = mujoco.MjModel.from_xml_string(kitchen_xml(layout))
        self.data = mujoco.MjData(self.model)
        self.camera = CameraIntrinsics.from_fovy(width, height, CAMERA_FOVY_DEG)
        self._renderer = mujoco.Renderer(self.model, height, width)
        self._hand_mocap = self.model.body_mocapid[self._body("hand")]
        self._particles = self._particle_bodies()
        self._released = np.zeros(len(self._particles), dtype=bool)
        self.grasped: str | None = None
        mujoco.mj_forward(self.model, self.data)
        self._groups, self.group_names = self._contact_groups()

    # -- lookup
    def _body(self, name: str) -> int:
        i = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if i < 0:
            raise NotFound(f"body {name!r} is not in the {self.layout.task} scene")
        return i

    def _particle_bodies(self) -> list[int]:
        kind = {"milk": "milk", "cereal": "cereal"}.get(self.layout.task)
        if kind is None:
            return []
        return [self._body(f"{kind}{i}") for i in range(self.layout.n_particles)]

    def body_pose(self, name: str) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """World position (3,) [m] and rotation matrix (3, 3) of body ``name``."""
        i = self._body(name)
        return self.data.xpos[i].copy(), self.data.xmat[i].reshape(3, 3).copy()

    def close(self) -> None:
        """Free the renderer's GL context."""
        self._renderer.close()

    # -- hand and grasp
    def set_hand(self, pos: NDArray[np.float64], quat: NDArray[np.float64]) -> None:
        """Place the mocap hand: position (3,) [m], orientation quaternion (4,) w, x, y, z."""
        self.data.mocap_pos[self._hand_mocap] = pos
        self.data.mocap_quat[self._hand_mocap] = quat

    def grasp(self, obj: str) -> None:
        """Weld ``obj`` to the hand with their current relative pose."""
        eq = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_EQUALITY, f"grip_{obj}")
        if eq < 0:
            raise NotFound(f"{obj!r} cannot be grasped in the {self.layout.task} scene")
        mujoco.mj_kinematics(self.model, self.data)
        h, o = self._body("hand"), self._body(obj)
        rel_pos, rel_quat = _relative_pose(self.data, h, o)
        self.model.eq_data[eq, 3:6] = rel_pos
        self.model.eq_data[eq, 6:10] = rel_quat
        self.model.eq_data[eq, 0:3] = 0.0
        self.data.eq_active[eq] = 1
        self.grasped = obj

    def release(self) -> None:
        """Switch every grip weld off."""
        self.data.eq_active[:] = 0
        self.grasped = None

    # -- particles
    def hold_parked(self) -> None:
        """Keep particles that are not yet released at their parking spots, at rest."""
        if not self._particles:
            return
        if not hasattr(self, "_park_qadr"):
            jnt = self.model.body_jntadr[self._particles]
            self._park_qadr = self.model.jnt_qposadr[jnt][:, None] + np.arange(7)
            self._park_vadr = self.model.jnt_dofadr[jnt][:, None] + np.arange(6)
            k = np.arange(len(self._particles))
            self._park_q = np.stack([PARK_X + 0.05 * k, 0 * k, 0 * k + 0.2, 1 + 0 * k,
                                     0 * k, 0 * k, 0 * k], axis=1).astype(np.float64)
        parked = ~self._released
        if parked.any():
            self.data.qpos[self._park_qadr[parked]] = self._park_q[parked]
            self.data.qvel[self._park_vadr[parked]] = 0.0

    def emit(self, at: NDArray[np.float64], velocity: NDArray[np.float64],
             rng: np.random.Generator) -> bool:
        """Release the next parked particle at ``at`` (3,) [m] with ``velocity`` (3,) [m/s].

        Returns:
            False when every particle is already released.
        """
        free = np.flatnonzero(~self._released)
        if free.size == 0:
            return False
        k = int(free[0])
        b = self._particles[k]
        adr = self.model.jnt_qposadr[self.model.body_jntadr[b]]
        vadr = self.model.jnt_dofadr[self.model.body_jntadr[b]]
        self.data.qpos[adr:adr + 3] = at + rng.uniform(-0.006, 0.006, 3)
        self.data.qvel[vadr:vadr + 3] = velocity + rng.normal(0.0, 0.05, 3)
        self._released[k] = True
        return True

    # -- stepping and sensing
    def step(self, n: int = 1) -> None:
        """Advance the physics by ``n`` steps of 1/600 s, holding parked particles."""
        for _ in range(n):
            self.hold_parked()
            mujoco.mj_step(self.model, self.data)

    def render_rgbd(self) -> tuple[NDArray[np.uint8], NDArray[np.float32]]:
        """Clean RGB (H, W, 3) uint8 and depth (H, W) float32 [m] from the kinect camera."""
        r = self._renderer
        r.update_scene(self.data, "kinect")
        rgb = r.render().copy()
        r.enable_depth_rendering()
        r.update_scene(self.data, "kinect")
        depth = r.render().copy()
        r.disable_depth_rendering()
        return rgb, depth.astype(np.float32)

    def render_segmentation(self) -> NDArray[np.int32]:
        """Body id of each pixel (H, W), -1 for none (ground truth for tests)."""
        r = self._renderer
        r.enable_segmentation_rendering()
        r.update_scene(self.data, "kinect")
        seg = r.render().copy()
        r.disable_segmentation_rendering()
        geom = seg[:, :, 0]
        body = np.where(geom >= 0, self.model.geom_bodyid[np.clip(geom, 0, None)], -1)
        return np.where(seg[:, :, 1] == mujoco.mjtObj.mjOBJ_GEOM, body, -1).astype(np.int32)

    def _contact_groups(self) -> tuple[NDArray[np.int64], tuple[str, ...]]:
        """Map each geom to a contact group: hand, table, each task body, particles, clutter."""
        names = ["hand", "table"]
        group = np.full(self.model.ngeom, -1, dtype=np.int64)
        for g in range(self.model.ngeom):
            gname = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
            bname = mujoco.mj_id2name(self.model, mujoco.mjtObj.mjOBJ_BODY,
                                      self.model.geom_bodyid[g]) or ""
            if bname == "hand":
                key = "hand"
            elif gname == "table":
                key = "table"
            elif bname.startswith(("milk", "cereal")) and bname[-1].isdigit():
                key = bname.rstrip("0123456789")
            elif bname.startswith("clutter") or bname == "world":
                continue
            else:
                key = bname
            if key not in names:
                names.append(key)
            group[g] = names.index(key)
        return group, tuple(names)

    def contact_matrix(self, max_distance: float = 0.002) -> NDArray[np.bool_]:
        """Which contact groups touch now: (G, G) symmetric.

        Two groups touch when MuJoCo reports a contact between them, or (for the hand, which
        is kinematic and grasps without pressing) when a hand geom is closer than
        ``max_distance`` [m] to a geom of the group (``mj_geomDistance``).
        """
        n = len(self.group_names)
        out = np.zeros((n, n), dtype=bool)
        ncon = self.data.ncon
        if ncon:
            a = self._groups[self.data.contact.geom1[:ncon]]
            b = self._groups[self.data.contact.geom2[:ncon]]
            ok = (a >= 0) & (b >= 0) & (a != b)
            out[a[ok], b[ok]] = True
        for hg, g, grp in self._hand_pairs:
            if not out[0, grp] and mujoco.mj_geomDistance(
                self.model, self.data, hg, g, max_distance, None
            ) < max_distance:
                out[0, grp] = True
        if self.grasped is not None:  # a held object touches the hand
            g = self.group_names.index(self.grasped)
            out[0, g] = True
        if self.layout.task == "bottle" and self._cap_on_thread():
            b, c = self.group_names.index("bottle"), self.group_names.index("cap")
            out[b, c] = True
        return out | out.T

    def _cap_on_thread(self) -> bool:
        """Whether the cap is still on the bottle's thread (MuJoCo has no threads).

        A real cap touches the neck through its thread while it is turned; the simulated cap
        rises off the flat seat by the thread pitch on every turn and would make contact
        changes no sensor could see. It is on the thread while its bottom is less than
        ``THREAD_ENGAGEMENT`` above the seat and its axis within the neck's radius.
        """
        cap, bottle = self.body_pose("cap")[0], self.body_pose("bottle")[0]
        gap = cap[2] - CAP_HALF_HEIGHT - NECK_TOP
        return bool(-0.002 < gap < THREAD_ENGAGEMENT
                    and np.hypot(*(cap[:2] - bottle[:2])) < NECK_RADIUS)

    @property
    def _hand_pairs(self) -> list[tuple[int, int, int]]:
        if not hasattr(self, "_hand_pairs_cache"):
            hand = np.flatnonzero(self._groups == 0)
            others = [g for g in range(self.model.ngeom)
                      if self._groups[g] > 0 and self.group_names[self._groups[g]]
                      not in ("milk", "cereal")]
            self._hand_pairs_cache = [(int(h), int(g), int(self._groups[g]))
                                      for h in hand for g in others]
        return self._hand_pairs_cache


def _relative_pose(data: mujoco.MjData, b1: int, b2: int) -> tuple[NDArray, NDArray]:
    """Pose of body b2 in the frame of body b1: position (3,), quaternion (4,) w, x, y, z."""
    q1_inv = np.zeros(4)
    mujoco.mju_negQuat(q1_inv, data.xquat[b1])
    rel_pos = np.zeros(3)
    mujoco.mju_rotVecQuat(rel_pos, data.xpos[b2] - data.xpos[b1], q1_inv)
    rel_quat = np.zeros(4)
    mujoco.mju_mulQuat(rel_quat, q1_inv, data.xquat[b2])
    return rel_pos, rel_quat
