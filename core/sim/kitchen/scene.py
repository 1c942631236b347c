"""The simulated kitchen of one demonstration: model, data, camera, grasping and particles.

The hand is a mocap body placed by :meth:`KitchenScene.set_hand`; grasping switches on a weld
equality between the hand and the object with the relative pose of the moment, releasing
switches it off. Milk and cereal particles are parked out of sight and released one by one
(:meth:`KitchenScene.emit`) from the box's spout while it is tilted; the camera sees the milk as
a stream and a pool (:meth:`KitchenScene.place_liquid`, :mod:`core.sim.kitchen.liquid`). The
camera renders RGB, depth and a segmentation (per body, or per contact group);
:meth:`KitchenScene.contact_matrix` gives the ground-truth contacts
(:mod:`core.sim.kitchen.contacts`).
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import NDArray

from core.errors import NotFound
from core.io import CameraIntrinsics
from core.sim.kitchen.camera import CAMERA_FOVY_DEG
from core.sim.kitchen.contacts import ContactSensor
from core.sim.kitchen.layout import Layout
from core.sim.kitchen.liquid import STREAM_CAPSULES, capsule_chain, pool_disc
from core.sim.kitchen.mjcf import BOWL_FLOOR_Z, BOWL_INNER_RADIUS, PARK_X, kitchen_xml

__all__ = ["KitchenScene"]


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
        self._park_qadr, self._park_vadr, self._park_q = self._parking()
        self.grasped: str | None = None
        self.pouring = False
        self._landed = np.zeros(len(self._particles), dtype=bool)
        self._drop_ids = np.asarray(self._particles, dtype=np.int64)
        self._drop_index = np.full(self.model.nbody, -1, dtype=np.int64)
        self._drop_index[self._drop_ids] = np.arange(len(self._particles))
        self._liquid = self._liquid_geoms()
        mujoco.mj_forward(self.model, self.data)
        self._contacts = ContactSensor(self.model, layout.task)
        self._groups, self.group_names = self._contacts.groups, self._contacts.names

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

    def _parking(self) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]:
        """The particles' qpos (P, 7) and qvel (P, 6) addresses and parking poses (P, 7)."""
        jnt = self.model.body_jntadr[self._particles]
        qadr = self.model.jnt_qposadr[jnt][:, None] + np.arange(7)
        vadr = self.model.jnt_dofadr[jnt][:, None] + np.arange(6)
        k = np.arange(len(self._particles))
        park = np.stack([PARK_X + 0.05 * k, 0 * k, 0 * k + 0.2, 1 + 0 * k, 0 * k, 0 * k, 0 * k],
                        axis=1).astype(np.float64)
        return qadr, vadr, park

    def _liquid_geoms(self) -> tuple[list[int], int] | None:
        """The stream's capsule geoms and the pool's geom (milk only)."""
        if self.layout.task != "milk":
            return None
        gid = lambda n: mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, n)  # noqa: E731
        return [gid(f"milk_stream{i}") for i in range(STREAM_CAPSULES)], gid("milk_pool")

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

    def place_liquid(self, spout: NDArray[np.float64] | None) -> None:
        """Draw the milk as the camera should see it: the stream and the pool (liquid.py).

        Call after ``mj_forward`` and before rendering. A released drop has landed (for good)
        once it touches the bowl, the table or a landed drop, or rests (slower than 5 cm/s);
        the stream runs from the spout (while pouring) through the drops still in flight,
        newest first; the pool holds the drops landed in the bowl.

        Args:
            spout: the spout's position (3,) [m] while milk leaves it, else None.
        """
        self.pouring = spout is not None
        if self._liquid is None:
            return
        m, d = self.model, self.data
        resting = np.linalg.norm(self._drop_velocity(), axis=1) < 0.05
        self._landed |= self._released & (self._drops_on_ground() | resting)
        flying = np.flatnonzero(self._released & ~self._landed)[::-1]
        pos = d.xpos[self._drop_ids]
        points = ([] if spout is None else [spout]) + [pos[k] for k in flying]
        caps, pool = self._liquid
        chain = capsule_chain(np.array(points)) if len(points) >= 2 else []
        for i, g in enumerate(caps):
            if i < len(chain):
                centre, quat, half = chain[i]
                m.geom_pos[g], m.geom_quat[g], m.geom_size[g, 1] = centre, quat, half
            else:
                m.geom_pos[g] = [PARK_X, -1.0 - 0.05 * i, 0.2]
        bowl = d.xpos[self._body("bowl")]
        inside = self._landed & (np.hypot(*(pos[:, :2] - bowl[:2]).T) < BOWL_INNER_RADIUS)
        disc = pool_disc(pos[inside, :2], bowl[:2], bowl[2] + BOWL_FLOOR_Z, BOWL_INNER_RADIUS)
        if disc is None:
            m.geom_pos[pool] = [PARK_X, -2.0, 0.2]
        else:
            m.geom_pos[pool], m.geom_size[pool, 0], m.geom_size[pool, 1] = disc
        mujoco.mj_kinematics(m, d)

    def _drops_on_ground(self) -> NDArray[np.bool_]:
        """Which drops touch the bowl, the table or a landed drop now (P,)."""
        out = np.zeros(len(self._particles), dtype=bool)
        n = self.data.ncon
        if n == 0:
            return out
        b1 = self.model.geom_bodyid[self.data.contact.geom1[:n]]
        b2 = self.model.geom_bodyid[self.data.contact.geom2[:n]]
        drop = self._drop_index  # body id -> drop index, -1 for other bodies
        ground = np.zeros(self.model.nbody, dtype=bool)
        ground[[0, self._body("bowl")]] = True  # the table is a geom of the world body
        ground[self._drop_ids[self._landed]] = True
        for a, b in ((b1, b2), (b2, b1)):
            hit = (drop[a] >= 0) & ground[b]
            out[drop[a][hit]] = True
        return out

    def _drop_velocity(self) -> NDArray[np.float64]:
        """The drops' linear velocities (P, 3) [m/s]."""
        return self.data.qvel[self._park_vadr[:, :3]]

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

    def _render_geoms(self) -> NDArray[np.int64]:
        """Geom id of each pixel (H, W), -1 for none."""
        r = self._renderer
        r.enable_segmentation_rendering()
        r.update_scene(self.data, "kinect")
        seg = r.render().copy()
        r.disable_segmentation_rendering()
        return np.where(seg[:, :, 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[:, :, 0], -1)

    def render_segmentation(self) -> NDArray[np.int32]:
        """Body id of each pixel (H, W), -1 for none (ground truth for tests)."""
        geom = self._render_geoms()
        body = np.where(geom >= 0, self.model.geom_bodyid[np.clip(geom, 0, None)], -1)
        return body.astype(np.int32)

    def render_groups(self) -> NDArray[np.int32]:
        """Contact group of each pixel (H, W) (:attr:`group_names`), -1 for none."""
        geom = self._render_geoms()
        return np.where(geom >= 0, self._groups[np.clip(geom, 0, None)], -1).astype(np.int32)

    def contact_matrix(self, max_distance: float = 0.002) -> NDArray[np.bool_]:
        """Which contact groups touch now: (G, G) symmetric, groups :attr:`group_names`.

        Two groups touch when MuJoCo reports a contact between them, or (for the hand, which
        is kinematic and grasps without pressing) when a hand geom is closer than
        ``max_distance`` [m] to a geom of the group (``mj_geomDistance``); a held object
        touches the hand, a cap on its thread the bottle, and the milk the carton while it is
        poured (:mod:`core.sim.kitchen.contacts`).
        """
        return self._contacts.matrix(self.data, self.grasped, max_distance, self.pouring)


def _relative_pose(data: mujoco.MjData, b1: int, b2: int) -> tuple[NDArray, NDArray]:
    """Pose of body b2 in the frame of body b1: position (3,), quaternion (4,) w, x, y, z."""
    q1_inv = np.zeros(4)
    mujoco.mju_negQuat(q1_inv, data.xquat[b1])
    rel_pos = np.zeros(3)
    mujoco.mju_rotVecQuat(rel_pos, data.xpos[b2] - data.xpos[b1], q1_inv)
    rel_quat = np.zeros(4)
    mujoco.mju_mulQuat(rel_quat, q1_inv, data.xquat[b2])
    return rel_pos, rel_quat
