"""A MuJoCo model drawn in a viser scene, one viser node per body and per visible geom.

Why our own bridge and not mjviser: mjviser (0.0.x) batches geoms into shared meshes, which
is fast for big scenes but hides the per-body nodes that the studio labels, selects and tests
by name. This bridge is small: one frame per body at ``{root}/{body}`` posed from
``MjData.xpos/xquat`` (world frame, w-x-y-z quaternions, as viser), and each geom as a child
primitive at its local pose. Primitives: plane -> grid, sphere, capsule (mesh), ellipsoid
(scaled sphere), cylinder, box, mesh. Height fields are not drawn.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
import viser

__all__ = ["MujocoScene", "capsule_mesh"]

_COLLISION_GROUP = 3  # MuJoCo convention: group >= 3 holds collision-only geoms.


def capsule_mesh(radius: float, half_length: float, segments: int = 16) -> tuple[np.ndarray, ...]:
    """Triangle mesh of a capsule along z, centred at the origin.

    Args:
        radius: hemisphere and cylinder radius [m].
        half_length: half the length of the cylindrical part [m].
        segments: subdivisions around and along each hemisphere.

    Returns:
        ``(vertices (V, 3) float32, faces (F, 3) uint32)``.
    """
    half = segments // 2
    lower = [(-np.pi / 2 + np.pi / 2 * k / half, -half_length) for k in range(half + 1)]
    upper = [(np.pi / 2 * k / half, half_length) for k in range(half + 1)]
    rings = lower + upper
    theta = np.linspace(0, 2 * np.pi, segments, endpoint=False)
    verts = [
        (radius * np.cos(phi) * np.cos(t), radius * np.cos(phi) * np.sin(t),
         radius * np.sin(phi) + off)
        for phi, off in rings for t in theta
    ]
    faces = []
    for r in range(len(rings) - 1):
        for s in range(segments):
            a, b = r * segments + s, r * segments + (s + 1) % segments
            c, d = a + segments, b + segments
            faces += [(a, b, d), (a, d, c)]
    return np.asarray(verts, np.float32), np.asarray(faces, np.uint32)


class MujocoScene:
    """The bodies and geoms of a MuJoCo model as viser scene nodes.

    Args:
        scene: the viser scene (``server.scene``).
        model: the compiled MuJoCo model.
        root: scene-graph prefix of every node.
    """

    def __init__(self, scene: viser.SceneApi, model: mujoco.MjModel, root: str = "/robot") -> None:
        self.model = model
        self.root = root
        self.body_names = [self._body_name(b) for b in range(model.nbody)]
        self._frames = [
            scene.add_frame(f"{root}/{name}", show_axes=False) for name in self.body_names
        ]
        self.geom_nodes: list[str] = []
        self.geom_node_of: dict[int, str] = {}  # geom index -> its node, for drawn geoms
        self._geom_handles: dict[str, viser.SceneNodeHandle] = {}
        for g in range(model.ngeom):
            added = self._add_geom(scene, g)
            if added is not None:
                self.geom_nodes.append(added[0])
                self.geom_node_of[g] = added[0]
                self._geom_handles[added[0]] = added[1]
        self.update(mujoco.MjData(model))

    @property
    def node_names(self) -> list[str]:
        """Every scene node this bridge made (body frames, then geoms)."""
        return [f"{self.root}/{n}" for n in self.body_names] + self.geom_nodes

    def set_visible(self, node: str, visible: bool) -> None:
        """Show or hide one geom node (``{root}/{body}/{geom}``)."""
        self._geom_handles[node].visible = visible

    def set_all_visible(self, visible: bool) -> None:
        """Show or hide the whole model (every body frame, hence every geom)."""
        for frame in self._frames:
            frame.visible = visible

    def update(self, data: mujoco.MjData) -> None:
        """Pose every body from ``data`` (runs ``mj_kinematics`` first)."""
        mujoco.mj_kinematics(self.model, data)
        self.set_poses(data.xpos, data.xquat)

    def set_poses(self, xpos: np.ndarray, xquat: np.ndarray) -> None:
        """Pose the bodies directly.

        Args:
            xpos: (nbody, 3) world positions [m].
            xquat: (nbody, 4) world orientations, w-x-y-z.
        """
        for frame, p, q in zip(self._frames, xpos, xquat, strict=True):
            frame.position = p
            frame.wxyz = q

    def _body_name(self, b: int) -> str:
        name = self.model.body(b).name
        return name if name else f"body_{b}"

    def _add_geom(self, scene: viser.SceneApi, g: int) -> tuple[str, viser.SceneNodeHandle] | None:
        m = self.model
        if m.geom_group[g] >= _COLLISION_GROUP or m.geom_rgba[g, 3] == 0:
            return None
        name = m.geom(g).name or f"geom_{g}"
        node = f"{self.root}/{self.body_names[m.geom_bodyid[g]]}/{name}"
        rgba = m.mat_rgba[m.geom_matid[g]] if m.geom_matid[g] >= 0 else m.geom_rgba[g]
        color = tuple(int(round(255 * c)) for c in rgba[:3])
        pose = {"position": m.geom_pos[g].copy(), "wxyz": m.geom_quat[g].copy()}
        opacity = float(rgba[3]) if rgba[3] < 1 else None
        adder = _ADDERS.get(int(m.geom_type[g]))
        if adder is None:
            return None
        return node, adder(scene, node, m, g, color, opacity, pose)


def _plane(scene, node, m, g, color, opacity, pose) -> viser.SceneNodeHandle:
    sx, sy = (float(s) if s > 0 else 5.0 for s in m.geom_size[g, :2])
    return scene.add_grid(node, width=2 * sx, height=2 * sy, plane_color=color, plane_opacity=1.0,
                   cell_size=0.1, section_size=0.5, **pose)


def _sphere(scene, node, m, g, color, opacity, pose) -> viser.SceneNodeHandle:
    return scene.add_icosphere(node, radius=float(m.geom_size[g, 0]), color=color, opacity=opacity,
                        **pose)


def _ellipsoid(scene, node, m, g, color, opacity, pose) -> viser.SceneNodeHandle:
    return scene.add_icosphere(node, radius=1.0, scale=tuple(float(s) for s in m.geom_size[g]),
                        color=color, opacity=opacity, **pose)


def _capsule(scene, node, m, g, color, opacity, pose) -> viser.SceneNodeHandle:
    verts, faces = capsule_mesh(float(m.geom_size[g, 0]), float(m.geom_size[g, 1]))
    return scene.add_mesh_simple(node, verts, faces, color=color, opacity=opacity, **pose)


def _cylinder(scene, node, m, g, color, opacity, pose) -> viser.SceneNodeHandle:
    radius, half = float(m.geom_size[g, 0]), float(m.geom_size[g, 1])
    return scene.add_cylinder(node, radius=radius, height=2 * half, color=color,
                              opacity=opacity, **pose)


def _box(scene, node, m, g, color, opacity, pose) -> viser.SceneNodeHandle:
    return scene.add_box(node, color=color, dimensions=tuple(2 * float(s) for s in m.geom_size[g]),
                  opacity=opacity, **pose)


def _mesh(scene, node, m, g, color, opacity, pose) -> viser.SceneNodeHandle:
    mid = m.geom_dataid[g]
    v0, nv = m.mesh_vertadr[mid], m.mesh_vertnum[mid]
    f0, nf = m.mesh_faceadr[mid], m.mesh_facenum[mid]
    return scene.add_mesh_simple(node, m.mesh_vert[v0:v0 + nv].astype(np.float32),
                          m.mesh_face[f0:f0 + nf].astype(np.uint32), color=color,
                          opacity=opacity, **pose)


_ADDERS: dict[int, Callable[..., viser.SceneNodeHandle]] = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): _plane,
    int(mujoco.mjtGeom.mjGEOM_SPHERE): _sphere,
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): _capsule,
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): _ellipsoid,
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): _cylinder,
    int(mujoco.mjtGeom.mjGEOM_BOX): _box,
    int(mujoco.mjtGeom.mjGEOM_MESH): _mesh,
}
