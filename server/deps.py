"""FastAPI dependencies as annotated types: the store, the library, the job runner."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from server.config import Settings
from server.jobs import JobRunner
from server.library import Library
from server.store import Store

__all__ = ["StoreDep", "LibraryDep", "RunnerDep", "SettingsDep"]


def _store(request: Request) -> Store:
    return request.app.state.store


def _library(request: Request) -> Library:
    return request.app.state.library


def _runner(request: Request) -> JobRunner:
    return request.app.state.runner


def _settings(request: Request) -> Settings:
    return request.app.state.settings


StoreDep = Annotated[Store, Depends(_store)]
LibraryDep = Annotated[Library, Depends(_library)]
RunnerDep = Annotated[JobRunner, Depends(_runner)]
SettingsDep = Annotated[Settings, Depends(_settings)]
