"""A MuJoCo kitchen table with the objects of the five kitchen tasks, and a scripted demonstrator.

Frame: world z up, table top at z = 0, the camera in front of the table (negative y) looking at
it, the demonstrator behind and to the right (positive x and y). Lengths in metres, quaternions
w, x, y, z.

Modules, one concept each: :mod:`.layout` (which objects stand where), :mod:`.mjcf` (the scene's
MJCF), :mod:`.camera` (the Kinect-like camera and its depth noise), :mod:`.scene`
(:class:`KitchenScene`: physics, hand, grasping, particles, rendering), :mod:`.contacts` (the
ground-truth contacts), :mod:`.hand` (the hand's grasp orientations and rotation helpers),
:mod:`.plan` (a demonstration's waypoints, grasps and labels), :mod:`.motions` (the task
scripts: :func:`plan_demo`) and :mod:`.recorder` (:func:`record_demo`: RGB-D, motion capture,
contacts). The embedded data set built from them is :mod:`core.sim.kitchen_dataset`; how the
camera and the contacts came to be what they are: docs/experiments/kitchen.md.
"""

import os

# Offscreen rendering on the CPU; only effective when this package is the first to import
# mujoco (the CLI and server should set MUJOCO_GL=egl themselves).
os.environ.setdefault("MUJOCO_GL", "egl")

from core.sim.kitchen.camera import (  # noqa: E402
    CAMERA_FOVY_DEG,
    CAMERA_POS,
    CAMERA_TARGET,
    kinect_noise,
)
from core.sim.kitchen.contacts import ContactSensor, cap_on_thread  # noqa: E402
from core.sim.kitchen.hand import FINGERTIP, PALM, R_SIDE, R_TOP, quat_of_matrix  # noqa: E402
from core.sim.kitchen.layout import TASK_OBJECTS, Layout, sample_layout  # noqa: E402
from core.sim.kitchen.mjcf import HAND_GEOMS, kitchen_xml  # noqa: E402
from core.sim.kitchen.motions import plan_demo  # noqa: E402
from core.sim.kitchen.plan import ACTIONS, DemoPlan, Waypoint, hand_pose, min_jerk  # noqa: E402
from core.sim.kitchen.recorder import FPS, PHYSICS_HZ, TRAJ_HZ, DemoClip, record_demo  # noqa: E402
from core.sim.kitchen.scene import KitchenScene  # noqa: E402

__all__ = [
    "CAMERA_FOVY_DEG",
    "CAMERA_POS",
    "CAMERA_TARGET",
    "HAND_GEOMS",
    "TASK_OBJECTS",
    "Layout",
    "KitchenScene",
    "ContactSensor",
    "sample_layout",
    "kitchen_xml",
    "kinect_noise",
    "cap_on_thread",
    "ACTIONS",
    "FPS",
    "PHYSICS_HZ",
    "TRAJ_HZ",
    "FINGERTIP",
    "PALM",
    "R_SIDE",
    "R_TOP",
    "Waypoint",
    "DemoPlan",
    "DemoClip",
    "plan_demo",
    "hand_pose",
    "record_demo",
    "min_jerk",
    "quat_of_matrix",
]
