"""FastAPI dependencies as annotated types: the services' context and the settings."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from server.config import Settings
from server.services import Context

__all__ = ["ContextDep", "SettingsDep"]


async def _context(request: Request) -> Context:  # async: no worker thread for a lookup
    return request.app.state.context


async def _settings(request: Request) -> Settings:
    return request.app.state.settings


ContextDep = Annotated[Context, Depends(_context)]
SettingsDep = Annotated[Settings, Depends(_settings)]
