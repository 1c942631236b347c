"""``GET /api/health``: is the server up, which versions run, where is the studio."""

from __future__ import annotations

import mujoco
import pinocchio
import viser
from fastapi import APIRouter, Request
from pydantic import BaseModel

import core
from server.studio_proxy import studio_url

__all__ = ["router", "Health"]

router = APIRouter(tags=["health"])


class Versions(BaseModel):
    """Versions of Apprentice and of the libraries it stands on."""

    apprentice: str
    mujoco: str
    pinocchio: str
    viser: str


class Health(BaseModel):
    """The answer of the health check."""

    status: str
    versions: Versions
    studio_url: str | None
    schema_version: int


@router.get("/health", response_model=Health)
async def health(request: Request) -> Health:
    """Report that the server runs, with versions and the studio's URL.

    On the event loop (no worker thread, no store lock): it answers in the loop's time alone.
    """
    state = request.app.state
    return Health(
        status="ok",
        versions=Versions(apprentice=core.__version__, mujoco=mujoco.__version__,
                          pinocchio=pinocchio.__version__, viser=viser.__version__),
        studio_url=studio_url(request),
        schema_version=state.store.version,
    )
