"""The MJCF of a kitchen scene, assembled per demonstration from its :class:`Layout`.

Frame: world z up, table top at z = 0, the camera in front of the table (negative y) looking at
it, the demonstrator behind and to the right (positive x and y). Lengths in metres.

The demonstrator's hand is a mocap body (palm, four fingers, thumb, forearm); each graspable
object has an inactive weld ``grip_<object>`` to the hand that grasping switches on. Liquid
(milk) and cereal are small free bodies, parked out of sight (x = :data:`PARK_X`) until they are
poured; the milk drops are hidden from the camera, which sees the stream and the pool drawn by
visual-only geoms (:mod:`core.sim.kitchen.liquid`).
"""

from __future__ import annotations

import math

import numpy as np

from core.sim.kitchen.camera import CAMERA_FOVY_DEG, CAMERA_POS, CAMERA_TARGET
from core.sim.kitchen.layout import Layout, check_task
from core.sim.kitchen.liquid import DROP_RADIUS, STREAM_CAPSULES, STREAM_RADIUS

__all__ = ["PARK_X", "NECK_TOP", "NECK_RADIUS", "CAP_HALF_HEIGHT", "SKIN", "HAND_GEOMS",
           "MILK_RGBA", "CARTON_RGBA", "BOWL_FLOOR_Z", "BOWL_INNER_RADIUS", "LIQUID_BODIES",
           "CLUTTER_COLOURS", "GRASPABLE", "kitchen_xml"]

PARK_X = 20.0  # [m] parked particles live far outside the view
NECK_TOP = 0.20  # [m] height of the bottle's neck top (the cap's seat)
NECK_RADIUS = 0.016  # [m]
CAP_HALF_HEIGHT = 0.0075  # [m]
SKIN = "0.86 0.66 0.55 1"
MILK_RGBA = "0.97 0.97 0.95 1"
CARTON_RGBA = "0.25 0.6 0.35 1"  # a printed carton: the white milk stands out against it
BOWL_FLOOR_Z = 0.008  # [m] the bowl floor's top
BOWL_INNER_RADIUS = 0.067  # [m]
HAND_GEOMS = ("palm", "finger0", "finger1", "finger2", "finger3", "thumb", "forearm")
LIQUID_BODIES = ("milk_stream", "milk_pool")
"""Visual-only bodies that show the milk to the camera (contact group ``milk``)."""
GRASPABLE: dict[str, tuple[str, ...]] = {"milk": ("milkbox",), "cereal": ("cerealbox",),
                                         "box": ("lid",), "bottle": ("cap",), "peg": ("peg",)}
"""The objects of each task the hand can grasp (each has a weld ``grip_<object>``)."""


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
        if kind == "milk":  # physics only: the camera sees the stream and the pool (liquid.py)
            geom = (f'type="sphere" size="{DROP_RADIUS}" rgba="{MILK_RGBA}" mass="0.002" '
                    'group="3"')
        else:
            shade = 0.75 + 0.25 * ((i * 37) % 11) / 10.0
            rgba = _v(0.78 * shade, 0.52 * shade, 0.22 * shade, 1)
            geom = f'type="ellipsoid" size="0.009 0.007 0.004" rgba="{rgba}" mass="0.001"'
        out.append(
            f'<body name="{kind}{i}" pos="{_v(PARK_X + 0.05 * i, 0, 0.2)}"><freejoint/>'
            f'<geom name="{kind}{i}" {geom}/></body>'
        )
    return "".join(out)


def _milk_visual_xml() -> str:
    """Visual-only geoms of the milk stream and pool, parked until placed (liquid.py)."""
    vis = f'contype="0" conaffinity="0" rgba="{MILK_RGBA}" mass="0"'
    caps = "".join(
        f'<geom name="milk_stream{i}" type="capsule" size="{STREAM_RADIUS} 0.001" '
        f'pos="{_v(PARK_X, -1.0 - 0.05 * i, 0.2)}" {vis}/>' for i in range(STREAM_CAPSULES))
    return (f'<body name="milk_stream">{caps}</body><body name="milk_pool">'
            f'<geom name="milk_pool" type="cylinder" size="0.01 0.001" '
            f'pos="{_v(PARK_X, -2.0, 0.2)}" {vis}/></body>')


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
        half, rgba = ((0.034, 0.034, 0.095), CARTON_RGBA) if box == "milkbox" else (
            (0.035, 0.07, 0.10), "0.95 0.75 0.1 1")
        kind = "milk" if layout.task == "milk" else "cereal"
        liquid = _milk_visual_xml() if kind == "milk" else ""
        return (_free_box(box, x, y, yaw, half, rgba, 0.3) + _bowl_xml(*o["bowl"][:2])
                + _particles_xml(kind, layout.n_particles) + liquid)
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
    check_task(layout.task)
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
      for o in GRASPABLE[layout.task])}</equality>
</mujoco>"""
