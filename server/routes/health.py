"""``GET /api/health``: is the server up, which versions run, where is the studio.

It also says how far the embedded data's first-start build got.
"""

from __future__ import annotations

import mujoco
import pinocchio
import viser
from fastapi import APIRouter, Request
from pydantic import BaseModel, Field

import core
from server.services import data
from server.studio_proxy import studio_url

__all__ = ["router", "Health", "DataBuild"]

router = APIRouter(tags=["health"])


class Versions(BaseModel):
    """Versions of Apprentice and of the libraries it stands on."""

    apprentice: str
    mujoco: str
    pinocchio: str
    viser: str


class DataBuild(BaseModel):
    """How far the embedded demonstration data's build got (recordings counted on disk)."""

    status: str = Field(description="building, done, failed, idle (not started) or off")
    stage: str = Field(description="what the build does now, in words")
    done: int = Field(description="recordings of the build on disk")
    total: int = Field(description="recordings the build ends with")
    elapsed_s: float = Field(description="time since the build started [s]")
    eta_s: float | None = Field(description="time left at the rate so far [s]; null before "
                                            "the first kitchen recording arrives")
    text: str = Field(description="the same in one line, as the landing page shows it")


class Health(BaseModel):
    """The answer of the health check."""

    status: str
    versions: Versions
    studio_url: str | None
    schema_version: int
    data: DataBuild


@router.get("/health", response_model=Health)
def health(request: Request) -> Health:
    """Report that the server runs, with versions, the studio's URL and the data build.

    In a worker thread (the data build's progress counts recordings on disk); the schema
    version is read without the store's lock, so it never waits behind a write.
    """
    state = request.app.state
    built = data.build_progress(state.context)
    return Health(
        status="ok",
        versions=Versions(apprentice=core.__version__, mujoco=mujoco.__version__,
                          pinocchio=pinocchio.__version__, viser=viser.__version__),
        studio_url=studio_url(request),
        schema_version=state.store.version,
        data=DataBuild(status=built.status, stage=built.stage, done=built.done,
                       total=built.total, elapsed_s=round(built.elapsed_s, 1),
                       eta_s=None if built.eta_s is None else round(built.eta_s, 1),
                       text=built.text),
    )
