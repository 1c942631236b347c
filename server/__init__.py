"""Apprentice's server: the FastAPI REST API and the viser studio (imports core, never back)."""

from server.app import create_app
from server.config import Settings
from server.store import Store

__all__ = ["create_app", "Settings", "Store"]
