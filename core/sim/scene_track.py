"""A MuJoCo model's shapes and body poses as pure data (:class:`core.io.scene_track.SceneTrack`).

:class:`SceneTrackRecorder` takes the shapes of the bodies worth drawing once from the model
(primitive geoms that are visible: not in a collision-only group >= 3, alpha > 0) and, at each
:meth:`SceneTrackRecorder.capture`, every such body's world pose from ``MjData.xpos/xquat``
(call after ``mj_forward`` or ``mj_kinematics``). Bodies whose geoms move inside their body
from frame to frame (like the kitchen's milk stream, drawn by re-placed geoms) can be left out
by name.
"""

from __future__ import annotations

from collections.abc import Collection

import mujoco
import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidData
from core.io.scene_track import SceneTrack

__all__ = ["SceneTrackRecorder"]

_TYPES = {
    int(mujoco.mjtGeom.mjGEOM_PLANE): "plane",
    int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
    int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
    int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
    int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder",
    int(mujoco.mjtGeom.mjGEOM_BOX): "box",
}
_COLLISION_GROUP = 3


def _drawn_geoms(model: mujoco.MjModel, skip: Collection[int]) -> NDArray[np.int64]:
    """Indices of the visible primitive geoms of bodies not in ``skip``."""
    keep = [g for g in range(model.ngeom)
            if int(model.geom_type[g]) in _TYPES and model.geom_group[g] < _COLLISION_GROUP
            and model.geom_rgba[g, 3] > 0 and int(model.geom_bodyid[g]) not in skip]
    return np.asarray(keep, dtype=np.int64)


def _rgba(model: mujoco.MjModel, g: int) -> NDArray[np.float64]:
    mat = model.geom_matid[g]
    return model.mat_rgba[mat] if mat >= 0 else model.geom_rgba[g]


class SceneTrackRecorder:
    """Collects the world poses of a model's drawn bodies, frame after frame.

    Args:
        model: the compiled model (its geoms' sizes and local poses are read now).
        skip_bodies: names of bodies to leave out.
    """

    def __init__(self, model: mujoco.MjModel, skip_bodies: Collection[str] = ()) -> None:
        skip = {mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, n) for n in skip_bodies}
        geoms = _drawn_geoms(model, skip - {-1})
        self.bodies = np.unique(model.geom_bodyid[geoms]).astype(np.int64)
        index = {int(b): i for i, b in enumerate(self.bodies)}
        self._names = np.array([model.body(int(b)).name or f"body_{b}" for b in self.bodies])
        self._geom_body = np.array([index[int(model.geom_bodyid[g])] for g in geoms], np.int32)
        self._geom_type = np.array([_TYPES[int(model.geom_type[g])] for g in geoms], dtype=str)
        self._geom_size = model.geom_size[geoms].astype(np.float32)
        self._geom_pos = model.geom_pos[geoms].astype(np.float32)
        self._geom_quat = model.geom_quat[geoms].astype(np.float32)
        self._geom_rgba = np.array([_rgba(model, int(g)) for g in geoms], np.float32).reshape(-1, 4)
        self._pos: list[NDArray[np.float32]] = []
        self._quat: list[NDArray[np.float32]] = []

    def capture(self, data: mujoco.MjData) -> None:
        """Keep the drawn bodies' current world poses as the next frame."""
        self._pos.append(data.xpos[self.bodies].astype(np.float32))
        self._quat.append(data.xquat[self.bodies].astype(np.float32))

    def track(self) -> SceneTrack:
        """The shapes and the poses captured so far (T = number of captures).

        Raises:
            InvalidData: nothing was captured.
        """
        if not self._pos:
            raise InvalidData("no frame was captured; call capture() once a frame")
        return SceneTrack(self._names, np.stack(self._pos), np.stack(self._quat),
                          self._geom_body, self._geom_type, self._geom_size, self._geom_pos,
                          self._geom_quat, self._geom_rgba)
