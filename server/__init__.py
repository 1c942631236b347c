"""Apprentice's server: the FastAPI REST API and the viser studio (imports core, never back)."""

import os

# MuJoCo picks its OpenGL platform when first imported, and several server modules import it:
# offscreen rendering on the CPU unless the user chose another platform.
os.environ.setdefault("MUJOCO_GL", "egl")

from server.app import create_app  # noqa: E402
from server.config import Settings  # noqa: E402
from server.store import Store  # noqa: E402

__all__ = ["create_app", "Settings", "Store"]
