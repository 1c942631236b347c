"""The viser studio: the MuJoCo scene bridge and the GUI."""

from server.studio.mujoco_scene import MujocoScene, capsule_mesh
from server.studio.studio import TAB_NAMES, Studio

__all__ = ["MujocoScene", "Studio", "TAB_NAMES", "capsule_mesh"]
