"""The FastAPI application: REST under /api, the landing page at /, the studio beside it.

``create_app(settings)`` builds the app; its lifespan opens the store, starts the viser studio
(its own thread and port) and stops both on shutdown. Run it with one uvicorn worker only: each
worker would start its own studio with its own state.
"""

from __future__ import annotations

import contextlib
import shutil
import threading
from collections.abc import AsyncIterator, Mapping
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from fastapi import FastAPI, Request
from fastapi.openapi.utils import get_openapi
from fastapi.responses import FileResponse, JSONResponse
from fastapi.staticfiles import StaticFiles

import core
from core.config import config_schema
from core.errors import ApprenticeError, NotFound, StoreError
from core.experiments.registry import EXPERIMENTS, ExperimentSpec, load_experiment
from server import studio_proxy
from server.access import TokenMiddleware, redact_token_in_logs, token_required
from server.body_limits import BodyLimitMiddleware
from server.config import Settings, is_loopback
from server.databuild import BuildPlan, DataBuilder, dataset_complete
from server.docs_pages import add_docs_pages
from server.host_check import HostCheckMiddleware
from server.library import Library
from server.response_cache import ResponseCache
from server.routes import extractions, health, models, recordings, runs
from server.runs import JobRunner, QueueFull
from server.runs.budget import RunBudget
from server.services import Context
from server.services.run_streams import RunStreams, TooManyStreams
from server.store import Store
from server.studio import Studio
from server.time_limits import TimeLimitMiddleware
from server.uploads import UploadTooLarge

__all__ = ["create_app", "STATIC_DIR"]

STATIC_DIR = Path(__file__).resolve().parent.parent / "static"


def create_app(
    settings: Settings | None = None,
    experiments: Mapping[str, ExperimentSpec] | None = None,
    build_plan: BuildPlan | None = None,
) -> FastAPI:
    """Build the Apprentice application.

    Args:
        settings: server settings; ``Settings()`` (loopback, default ports) when omitted.
        experiments: the experiments runs may start (``core.experiments.registry``'s table
            by default).
        build_plan: what the first-start data build makes when ``settings.build_data`` is set
            (default: the motion examples and the whole kitchen set).

    Returns:
        The FastAPI app. Its lifespan starts the store and the studio.
    """
    settings = settings or Settings()

    @asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        store = Store(settings.db_path)
        store.mark_interrupted()
        library = Library(store, settings.recordings_path, settings.data_dir / "uploads")
        shutil.rmtree(settings.data_dir / "staging", ignore_errors=True)  # uploads cut short
        library.clean_partial_writes()
        library.sync()
        runner = JobRunner(store, settings.max_concurrent_runs, settings.max_queued_runs,
                           experiments=experiments, executor=settings.executor,
                           ray_address=settings.ray_address, budget=run_budget(settings))
        builder = None
        if settings.build_data and not dataset_complete(settings.recordings_path):
            builder = DataBuilder(settings.recordings_path, library,
                                  settings.data_dir / "logs" / "generate-kitchen.log",
                                  build_plan or BuildPlan())
        context = Context(settings, store, library, runner, builder)
        app.state.run_streams = RunStreams(context, settings.max_open_streams)
        redact_token_in_logs()  # uvicorn has set its loggers up by now
        studio = (Studio(settings.studio_bind, settings.studio_port, context=context)
                  if settings.studio else None)
        app.state.settings, app.state.store, app.state.studio = settings, store, studio
        app.state.context = context
        app.state.response_cache = ResponseCache(store)
        if builder is not None:
            builder.start()
        app.state.builder = builder
        runner.start()
        threading.Thread(target=_preload, args=(runner.experiments,), daemon=True,
                         name="apprentice-preload").start()
        if studio is not None:
            studio.start()
        try:
            yield
        finally:
            if builder is not None:
                builder.stop()
            if studio is not None:
                studio.stop()
            if getattr(app.state, "studio_client", None) is not None:
                await app.state.studio_client.aclose()
            context.jobs.close()
            runner.stop()
            store.close()

    app = FastAPI(title="Apprentice", version=core.__version__, lifespan=lifespan,
                  description="A teaching studio for robots: learning by demonstration.",
                  max_body_size=settings.max_upload_bytes, docs_url=None, redoc_url=None)
    add_docs_pages(app)
    for module in (health, recordings, models, runs, extractions):
        app.include_router(module.router, prefix="/api")
    app.include_router(studio_proxy.router)
    _add_middleware(app, settings)
    _add_error_handlers(app)
    _add_config_schemas(app, experiments)
    app.mount("/static", StaticFiles(directory=STATIC_DIR), name="static")

    @app.get("/", include_in_schema=False)
    def index() -> FileResponse:
        return FileResponse(STATIC_DIR / "index.html")

    return app


def run_budget(settings: Settings) -> RunBudget:
    """What each run may use, from the settings."""
    return RunBudget(wall_s=settings.run_wall_s, memory_bytes=settings.run_memory_bytes,
                     max_events=settings.run_max_events, max_rollouts=settings.run_max_rollouts)


def _add_middleware(app: FastAPI, settings: Settings) -> None:
    """From the outside in: Host and Origin, the token, the time limit, the body budget.

    (Starlette runs the middleware added last first.) The body is read inside the time limit,
    so a body that trickles in is cut off too.
    """
    app.add_middleware(BodyLimitMiddleware, max_bytes=settings.max_body_bytes,
                       max_depth=settings.max_json_depth)
    app.add_middleware(TimeLimitMiddleware, limit_s=settings.request_timeout_s,
                       upload_limit_s=settings.upload_timeout_s)
    required = token_required(settings.host, settings.token)
    if required is not None:
        app.add_middleware(TokenMiddleware, token=required)
    app.add_middleware(HostCheckMiddleware, check_host=is_loopback(settings.host))


def _preload(experiments: Mapping[str, ExperimentSpec]) -> None:
    """Import every experiment's module now, so that starting a run does not wait for it.

    An experiment that cannot be imported is reported when a run asks for it, not here.
    """
    for name in experiments:
        with contextlib.suppress(ApprenticeError):
            load_experiment(name, experiments)


def _add_config_schemas(app: FastAPI, experiments: Mapping[str, ExperimentSpec] | None) -> None:
    """Show each experiment's config schema (with its bounds) as ``RunIn.config`` in OpenAPI.

    The schemas are made when the OpenAPI page is first asked for, from the config classes
    (:func:`core.config.config_schema`); validation itself stays in core (``make_config``).
    """
    table = dict(EXPERIMENTS if experiments is None else experiments)

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            schema = get_openapi(title=app.title, version=app.version, routes=app.routes,
                                 description=app.description)
            configs = [config_schema(load_experiment(name, table).config_type)
                       for name in table]
            run_in = schema["components"]["schemas"]["RunIn"]["properties"]["config"]
            run_in["oneOf"] = configs
            run_in["description"] = ("the experiment's config fields, nested (one schema per "
                                     "experiment, titled by its config class)")
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]


ERROR_STATUS: dict[type[ApprenticeError], int] = {
    NotFound: 404,
    UploadTooLarge: 413,
    QueueFull: 429,
    TooManyStreams: 429,
    StoreError: 503,
    ApprenticeError: 422,  # any other bad input; the most specific class above wins
}


def _add_error_handlers(app: FastAPI) -> None:
    """Map project errors to answers whose detail is the error's message (ERROR_STATUS)."""

    async def handler(_: Request, exc: Exception) -> JSONResponse:
        status = next(code for kind, code in ERROR_STATUS.items() if isinstance(exc, kind))
        return JSONResponse({"detail": str(exc)}, status_code=status)

    for kind in ERROR_STATUS:
        app.add_exception_handler(kind, handler)
    app.add_exception_handler(MemoryError, _out_of_memory)
    app.add_exception_handler(RecursionError, _too_deep)


_READS = frozenset({"GET", "HEAD", "OPTIONS"})


async def _out_of_memory(request: Request, _: Exception) -> JSONResponse:
    """413 when a request's input needed more memory than there is; 503 for a read."""
    if request.method in _READS:
        return JSONResponse({"detail": "the server ran out of memory answering this request; "
                                       "try again later"}, status_code=503,
                            headers={"retry-after": "5"})
    return JSONResponse({"detail": "the input needs more memory than the server can give it; "
                                   "send a smaller one (see the limits in the README)"},
                        status_code=413)


async def _too_deep(_: Request, __: Exception) -> JSONResponse:
    return JSONResponse({"detail": "the input is nested too deeply to be read"},
                        status_code=422)
