"""FastAPI dependencies as annotated types: the services' context and the settings."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from server.config import Settings
from server.services import Context
from server.services.run_streams import RunStreams

__all__ = ["ContextDep", "SettingsDep", "StreamsDep"]


async def _context(request: Request) -> Context:  # async: no worker thread for a lookup
    return request.app.state.context


async def _settings(request: Request) -> Settings:
    return request.app.state.settings


async def _streams(request: Request) -> RunStreams:
    return request.app.state.run_streams


ContextDep = Annotated[Context, Depends(_context)]
StreamsDep = Annotated[RunStreams, Depends(_streams)]
SettingsDep = Annotated[Settings, Depends(_settings)]
