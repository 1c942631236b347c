"""The robot of a learning run replaying its latest policy in the 3-D scene.

A :class:`~core.experiments.replay.Replay` (the policy's joint path, sent by the run's worker
with its progress reports) is played in a loop on the experiment's robot by forward kinematics
only: at each tick the joint angles are interpolated between frames, written into ``qpos`` by
joint name, and :class:`MujocoScene` poses the bodies from ``mj_kinematics``. No physics runs.

The robot stands in its own bay, ``/replay`` at :data:`BAY` beside the recordings' table, on a
small floor grid (the models' own floor planes are not drawn). Under ``/replay/robot`` the body
frames are posed exactly as MuJoCo's ``xpos`` / ``xquat`` (the planar arm's plane is turned
upright by the ``/replay/robot`` frame itself). Replays shorter than :data:`MIN_LOOP_S` play
slowed down to that length (the via-point motion lasts 0.5 s); each loop holds the last frame
for :data:`HOLD_S`.

Threads: :meth:`PolicyReplay.show` may be called from any thread (the job runner's
dispatcher); the newest replay wins and is applied by the player thread, or by the next call
that poses the robot, under one lock.
"""

from __future__ import annotations

import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import mujoco
import numpy as np
import viser

from core.errors import InvalidParameter
from core.experiments.replay import Replay
from core.sim.cup_arm import CUP_ARM_JOINTS, cup_arm_mjcf_path
from core.sim.humanoid import G1_JOINTS, build_scene_spec
from core.sim.planar_arm import PlanarArm
from server.studio.mujoco_scene import MujocoScene

__all__ = ["BAY", "HOLD_S", "MIN_LOOP_S", "PolicyReplay", "ReplayRobot", "replay_robot",
           "interpolate"]

BAY = (0.0, 2.5, 0.0)  # [m] where the replayed robot stands (the recordings' table is at 0)
HOLD_S = 0.5  # [s] the last frame is held this long before the loop starts again
MIN_LOOP_S = 2.0  # [s] shorter replays are slowed down to this length
_TICK_S = 0.05
_UPRIGHT = (float(np.cos(np.pi / 4)), float(np.sin(np.pi / 4)), 0.0, 0.0)  # +90 deg about x
Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class ReplayRobot:
    """A replay's robot: its model, where its joints go in ``qpos``, how it stands in the bay.

    Attributes:
        model: the MuJoCo model.
        qpos_index: (J,) ``qpos`` address of each replayed joint, in the replay's order.
        base_adr: ``qpos`` address of the free base (7 numbers), or -1.
        wxyz: orientation of the model in the bay (w, x, y, z).
        lift: height of the model's origin above the bay's floor [m].
        camera: camera position and look-at point, relative to the bay [m].
    """

    model: mujoco.MjModel
    qpos_index: np.ndarray
    base_adr: int
    wxyz: tuple[float, float, float, float]
    lift: float
    camera: tuple[Vec3, Vec3]


def _qpos_index(model: mujoco.MjModel, names: tuple[str, ...]) -> np.ndarray:
    return np.array([model.joint(n).qposadr[0] for n in names], dtype=int)


@lru_cache(maxsize=4)
def _robot(robot: str, n_links: int, link_length: float) -> ReplayRobot:
    if robot == "planar_arm":
        arm = PlanarArm(n_links, link_length)
        reach = n_links * link_length
        return ReplayRobot(arm.mj_model, _qpos_index(arm.mj_model, arm.joint_names), -1,
                           _UPRIGHT, 0.05, ((0.55 * reach, -1.4 * reach, 0.75 * reach),
                                            (0.55 * reach, 0.0, 0.3 * reach)))
    if robot == "cup_arm":
        model = mujoco.MjModel.from_xml_path(str(cup_arm_mjcf_path()))
        return ReplayRobot(model, _qpos_index(model, CUP_ARM_JOINTS), -1, (1.0, 0.0, 0.0, 0.0),
                           0.0, ((1.45, -1.35, 0.95), (0.45, 0.0, 0.3)))
    if robot != "g1":
        raise InvalidParameter(f"no replay robot {robot!r}")
    model = build_scene_spec().compile()
    free = [j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    return ReplayRobot(model, _qpos_index(model, G1_JOINTS), int(model.jnt_qposadr[free[0]]),
                       (1.0, 0.0, 0.0, 0.0), 0.0, ((1.9, -1.9, 1.3), (0.0, 0.0, 0.7)))


def replay_robot(replay: Replay) -> ReplayRobot:
    """The (cached) robot a replay plays on.

    Raises:
        InvalidParameter: the replay's joint count does not match its robot.
    """
    params = replay.params
    robot = _robot(replay.robot, int(params.get("n_links", 0)),
                   float(params.get("link_length", 0.0)))
    if replay.q.shape[1] != len(robot.qpos_index):
        raise InvalidParameter(f"a {replay.robot} replay needs {len(robot.qpos_index)} joints, "
                               f"got {replay.q.shape[1]}")
    return robot


def interpolate(replay: Replay, t: float) -> np.ndarray:
    """Joint angles (J,) [rad] at time t [s], linear between frames, held outside them."""
    times = replay.t
    if len(times) == 1 or t <= times[0]:
        return replay.q[0].copy()
    if t >= times[-1]:
        return replay.q[-1].copy()
    k = int(np.searchsorted(times, t, side="right"))  # times[k - 1] <= t < times[k]
    span = times[k] - times[k - 1]
    a = 0.0 if span <= 0 else (t - times[k - 1]) / span
    return (1 - a) * replay.q[k - 1] + a * replay.q[k]


class PolicyReplay:
    """Loop a policy's joint path on its robot in the viser scene.

    Args:
        server: the viser server.
        root: scene-graph name of the bay.
        bay: where the bay stands in the world [m].
    """

    def __init__(self, server: viser.ViserServer, root: str = "/replay", bay: Vec3 = BAY) -> None:
        self.server, self.root, self.bay = server, root, np.asarray(bay, float)
        self.replay: Replay | None = None
        self.robot: ReplayRobot | None = None
        self.scene: MujocoScene | None = None
        self.playing = True
        self.time = 0.0  # [s] the replay time last shown
        self._pending: Replay | None = None
        self._data: mujoco.MjData | None = None
        self._clock = time.monotonic()
        self._lock = threading.RLock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._followers: list[Callable[[float], object]] = []
        self.solo_duration = 0.0  # [s] with no replay, followers loop over this long
        self.visible = True  # the bay is shown (set_visible)

    def add_follower(self, follower: Callable[[float], object]) -> None:
        """Call ``follower(t)`` whenever the robot is posed, t the demonstration's time [s].

        t is the replay's time minus its ``params["demo_start_s"]`` (when the demonstrated
        motion starts in the replay); with no replay and :attr:`solo_duration` > 0 the player
        loops t over that long by itself, so a demonstration plays before any run has sent a
        replay.
        """
        with self._lock:
            self._followers.append(follower)

    @property
    def robot_root(self) -> str:
        """Scene-graph prefix of the robot's body frames."""
        return f"{self.root}/robot"

    @property
    def speed(self) -> float:
        """Replay time per wall time: 1, or less for replays shorter than MIN_LOOP_S."""
        duration = self.replay.duration if self.replay is not None else 0.0
        return min(1.0, duration / MIN_LOOP_S) if duration > 0 else 1.0

    def start(self) -> None:
        """Start the player thread."""
        self._thread = threading.Thread(target=self._run, name="studio-replay", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        """Stop the player thread."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)

    def show(self, replay: Replay) -> None:
        """Replay this from now on (any thread; applied by the player or the next pose).

        Raises:
            InvalidParameter: the replay does not fit its robot.
        """
        replay_robot(replay)  # check now, in the caller's thread (the models are cached)
        with self._lock:
            self._pending = replay

    def set_visible(self, visible: bool) -> None:
        """Show or hide the whole bay (its scene node ``root``), now and when redrawn."""
        self.visible = bool(visible)
        handle = self.server.scene.get_handle_by_name(self.root)
        if handle is not None:
            handle.visible = self.visible

    def clear(self) -> None:
        """Remove the robot and forget the replay."""
        with self._lock:
            self._pending = None
            self.replay = self.robot = self.scene = None
            self.server.scene.remove_by_name(self.root)

    def show_frame(self, k: int) -> np.ndarray:
        """Pause and show frame k exactly; return the ``qpos`` posed.

        Raises:
            InvalidParameter: no replay, or k outside its frames.
        """
        with self._lock:
            self._apply_pending()
            if self.replay is None:
                raise InvalidParameter("there is no replay to show")
            if not 0 <= k < len(self.replay.t):
                raise InvalidParameter(f"frame {k} is outside 0 .. {len(self.replay.t) - 1}")
            self.playing = False
            return self._pose(float(self.replay.t[k]))

    def qpos(self, q: np.ndarray) -> np.ndarray:
        """The robot's ``qpos`` with the replayed joints q (J,) and the replay's base."""
        assert self.robot is not None and self.replay is not None
        qpos = self.robot.model.qpos0.copy()
        if self.robot.base_adr >= 0 and self.replay.base is not None:
            qpos[self.robot.base_adr:self.robot.base_adr + 7] = self.replay.base
        qpos[self.robot.qpos_index] = q
        return qpos

    def look(self) -> None:
        """Point every connected browser's camera at the robot."""
        with self._lock:
            self._apply_pending()
            if self.robot is None:
                return
            position, target = (self.bay + np.asarray(v) for v in self.robot.camera)
        for client in self.server.get_clients().values():
            with client.atomic():
                client.camera.position = tuple(position)
                client.camera.look_at = tuple(target)

    # -- internals ---------------------------------------------------------------------------

    def _run(self) -> None:
        while not self._stop.wait(_TICK_S):
            try:
                with self._lock:
                    self._apply_pending()
                    if self.replay is not None and self.playing:
                        self._pose(self._loop_time())
                    elif self.replay is None and self.playing and self.solo_duration > 0:
                        self._tell(self._solo_time())
            except Exception:  # the player must outlive a bad frame
                traceback.print_exc()
                time.sleep(0.5)

    def _loop_time(self) -> float:
        assert self.replay is not None
        period = self.replay.duration / self.speed + HOLD_S
        elapsed = (time.monotonic() - self._clock) % period
        return min(elapsed * self.speed, self.replay.duration)

    def _solo_time(self) -> float:
        period = self.solo_duration + HOLD_S
        return min((time.monotonic() - self._clock) % period, self.solo_duration)

    def _tell(self, t: float) -> None:
        for follower in list(self._followers):
            follower(t)

    def _apply_pending(self) -> None:
        replay, self._pending = self._pending, None
        if replay is None:
            return
        robot = replay_robot(replay)
        if robot is not self.robot:
            self._build(robot)
        self.replay, self._clock = replay, time.monotonic()
        self._pose(0.0)

    def _build(self, robot: ReplayRobot) -> None:
        scene = self.server.scene
        scene.remove_by_name(self.root)
        scene.add_frame(self.root, show_axes=False, position=tuple(self.bay),
                        visible=self.visible)
        scene.add_grid(f"{self.root}/floor", width=2.0, height=2.0, cell_size=0.1,
                       section_size=0.5, position=(0.0, 0.0, -0.001))
        scene.add_frame(self.robot_root, show_axes=False, wxyz=robot.wxyz,
                        position=(0.0, 0.0, robot.lift))
        self.scene = MujocoScene(scene, robot.model, root=self.robot_root)
        planes = np.flatnonzero(robot.model.geom_type == mujoco.mjtGeom.mjGEOM_PLANE)
        for g in planes:
            if int(g) in self.scene.geom_node_of:
                self.scene.set_visible(self.scene.geom_node_of[int(g)], False)
        self.robot, self._data = robot, mujoco.MjData(robot.model)

    def _pose(self, t: float) -> np.ndarray:
        assert self.replay is not None and self.scene is not None and self._data is not None
        qpos = self.qpos(interpolate(self.replay, t))
        self._data.qpos[:] = qpos
        with self.server.atomic():
            self.scene.update(self._data)
        self.time = t
        self._tell(t - float(self.replay.params.get("demo_start_s", 0.0)))
        return qpos
