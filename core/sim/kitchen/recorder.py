"""Recording a scripted demonstration: physics 600 Hz, motion capture 100 Hz, RGB-D 30 Hz.

Beside the sensors' data the recorder keeps the ground truth the vision is scored against:
the contacts of the contact groups and how many pixels of each group the camera sees; and
the scene itself (:class:`core.io.scene_track.SceneTrack`): every drawn body's world pose at
every frame, so a viewer can show the objects and the hand where MuJoCo had them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from core.io.scene_track import SceneTrack
from core.sim.kitchen.camera import kinect_noise
from core.sim.kitchen.mjcf import LIQUID_BODIES
from core.sim.kitchen.plan import DemoPlan, hand_pose
from core.sim.kitchen.scene import KitchenScene
from core.sim.scene_track import SceneTrackRecorder

__all__ = ["PHYSICS_HZ", "TRAJ_HZ", "FPS", "DemoClip", "record_demo", "mujoco_forward"]

PHYSICS_HZ = 600
TRAJ_HZ = 100
FPS = 30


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
        visible: (T, G) int32 pixels of each contact group in the image (ground truth).
        group_names: (G,) the contact groups.
        segmentation: (T, H, W) int16 body id of every pixel (-1 none), when asked for.
        object_position: (3,) [m] initial position of the grasped object.
        segments: ((action, start, end), ...) in frames, half-open, covering [0, T).
        scene: shapes and world poses of the drawn bodies at every frame (T frames; the milk
            stream and pool, drawn by re-placed geoms, are left out).
    """

    rgb: NDArray[np.uint8]
    depth: NDArray[np.float32]
    t: NDArray[np.float64]
    hand: NDArray[np.float64]
    contacts: NDArray[np.uint8]
    contact_pairs: NDArray[np.str_]
    visible: NDArray[np.int32]
    group_names: NDArray[np.str_]
    object_position: NDArray[np.float64]
    segments: tuple[tuple[str, int, int], ...]
    segmentation: NDArray[np.int16] | None = None
    scene: SceneTrack | None = None


def _grasp_state(plan: DemoPlan, t: float) -> bool:
    return any(a <= t < b for a, b in plan.grasps)


def _pouring(plan: DemoPlan, t: float) -> bool:
    return plan.task == "milk" and plan.emit is not None and plan.emit[0] <= t < plan.emit[1]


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
                mocap_noise: float = 0.0004, segmentation: bool = False) -> DemoClip:
    """Run the plan in the scene: physics at 600 Hz, motion capture at 100 Hz, RGB-D at 30 Hz.

    Args:
        scene: a fresh scene of the plan's layout.
        plan: the demonstration.
        rng: noise of the depth camera, the motion capture and the particles.
        mocap_noise: standard deviation of the motion-capture position noise [m].
        segmentation: also keep every frame's body segmentation (ground truth for tests).

    Returns:
        The recorded clip; frame k is at time k / 30 s, sample n at n / 100 s.
    """
    n_frames = int(math.floor(plan.duration * FPS)) + 1
    n_steps = (n_frames - 1) * (PHYSICS_HZ // FPS)
    groups = scene.group_names
    iu = np.triu_indices(len(groups), 1)
    rgb, depth, contacts, hand, visible, bodies = [], [], [], [], [], []
    held, emitted = False, 0
    track = SceneTrackRecorder(scene.model, skip_bodies=LIQUID_BODIES)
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
            scene.place_liquid(_spout(scene, plan.task)[0] if _pouring(plan, t) else None)
            track.capture(scene.data)
            c, d = scene.render_rgbd()
            rgb.append(c)
            depth.append(kinect_noise(d, rng))
            contacts.append(scene.contact_matrix()[iu])
            g = scene.render_groups()
            visible.append(np.bincount(g[g >= 0], minlength=len(groups)))
            if segmentation:
                bodies.append(scene.render_segmentation().astype(np.int16))
        if step < n_steps:
            scene.step(1)
    t_traj = np.arange(len(hand)) / TRAJ_HZ
    pairs = np.array([[groups[i], groups[j]] for i, j in zip(*iu, strict=True)])
    segs = _frame_segments(plan, n_frames)
    return DemoClip(np.stack(rgb), np.stack(depth), t_traj, np.asarray(hand),
                    np.asarray(contacts, dtype=np.uint8), pairs,
                    np.asarray(visible, dtype=np.int32), np.array(groups), obj_pos, segs,
                    np.stack(bodies) if segmentation else None, track.track())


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
