"""A recording's 3-D scene (:class:`core.io.scene_track.SceneTrack`) as viser nodes.

One frame per body at ``{root}/{body}``, posed at the cursor's frame from the track's world
poses (w-x-y-z quaternions, as viser), and each shape as a child primitive at its local pose:
plane -> box of 2 mm, sphere, capsule (mesh), ellipsoid (scaled sphere), cylinder, box.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import viser

from core.io.scene_track import SceneTrack
from server.studio.mujoco_scene import capsule_mesh

__all__ = ["SceneTrackView"]

_PLANE_THICKNESS = 0.002  # [m]
_PLANE_DEFAULT_HALF = 1.0  # [m] MuJoCo's infinite plane (size 0) drawn this big
Node = viser.SceneNodeHandle
Adder = Callable[[viser.SceneApi, str, np.ndarray, dict], Node]


class SceneTrackView:
    """The bodies and shapes of a scene track as viser scene nodes, posed per frame.

    Args:
        scene: the viser scene (``server.scene``).
        track: the recording's scene track.
        root: scene-graph prefix of every node (replaced if it exists).
    """

    def __init__(self, scene: viser.SceneApi, track: SceneTrack, root: str) -> None:
        self.track, self.root = track, root
        scene.remove_by_name(root)
        self.root_frame = scene.add_frame(root, show_axes=False)
        self.body_names = [str(n) for n in track.body_names]
        self.frames = {name: scene.add_frame(f"{root}/{name}", show_axes=False)
                       for name in self.body_names}
        self.shape_nodes: list[str] = []
        for g in range(len(track.geom_type)):
            self.shape_nodes.append(self._add_shape(scene, g))
        self.show(0)

    def show(self, k: int) -> None:
        """Pose every body as at frame ``k`` (clamped to the track)."""
        k = int(np.clip(k, 0, self.track.frame_count - 1))
        pos, quat = self.track.body_pos[k], self.track.body_quat[k]
        for b, name in enumerate(self.body_names):
            frame = self.frames[name]
            frame.position = pos[b].astype(np.float64)
            frame.wxyz = quat[b].astype(np.float64)

    def _add_shape(self, scene: viser.SceneApi, g: int) -> str:
        t = self.track
        body = self.body_names[int(t.geom_body[g])]
        node = f"{self.root}/{body}/shape{g}"
        rgba = t.geom_rgba[g]
        style = {"color": tuple(int(round(255 * c)) for c in rgba[:3]),
                 "opacity": float(rgba[3]) if rgba[3] < 1 else None,
                 "position": tuple(float(x) for x in t.geom_pos[g]),
                 "wxyz": tuple(float(x) for x in t.geom_quat[g])}
        _ADDERS[str(t.geom_type[g])](scene, node, t.geom_size[g].astype(float), style)
        return node


def _plane(scene: viser.SceneApi, node: str, size: np.ndarray, style: dict) -> Node:
    sx, sy = (float(s) if s > 0 else _PLANE_DEFAULT_HALF for s in size[:2])
    return scene.add_box(node, dimensions=(2 * sx, 2 * sy, _PLANE_THICKNESS), **style)


def _sphere(scene: viser.SceneApi, node: str, size: np.ndarray, style: dict) -> Node:
    return scene.add_icosphere(node, radius=float(size[0]), **style)


def _ellipsoid(scene: viser.SceneApi, node: str, size: np.ndarray,
               style: dict) -> Node:
    sx, sy, sz = (float(s) for s in size)
    return scene.add_icosphere(node, radius=1.0, scale=(sx, sy, sz), **style)


def _capsule(scene: viser.SceneApi, node: str, size: np.ndarray, style: dict) -> Node:
    verts, faces = capsule_mesh(float(size[0]), float(size[1]))
    return scene.add_mesh_simple(node, verts, faces, **style)


def _cylinder(scene: viser.SceneApi, node: str, size: np.ndarray,
              style: dict) -> Node:
    return scene.add_cylinder(node, radius=float(size[0]), height=2 * float(size[1]), **style)


def _box(scene: viser.SceneApi, node: str, size: np.ndarray, style: dict) -> Node:
    return scene.add_box(node, dimensions=2.0 * size, **style)


_ADDERS: dict[str, Adder] = {"plane": _plane, "sphere": _sphere, "ellipsoid": _ellipsoid,
                             "capsule": _capsule, "cylinder": _cylinder, "box": _box}
