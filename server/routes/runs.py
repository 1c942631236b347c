"""``/api/runs``: start learning runs, list, get, cancel, stream progress as SSE."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Header, Query, Response
from fastapi.responses import StreamingResponse

from server.deps import ContextDep, StreamsDep
from server.response_cache import CacheDep
from server.schemas import RunIn, RunOut, problems
from server.services import Context, RunEvent, RunRow, runs

__all__ = ["router", "run_out", "MAX_EVENT_ID"]

router = APIRouter(tags=["runs"])
_ERRORS = problems(404, 422, 429)


def run_out(ctx: Context, row: RunRow, with_result: bool = True,
            summary: tuple[int, RunEvent | None] | None = None) -> RunOut:
    """A run with its last metrics and event count (``summary``: read already)."""
    count, last = runs.event_summary(ctx, row.id) if summary is None else summary
    return RunOut(id=row.id, experiment=row.experiment, status=row.status, config=row.config,
                  created_at=row.created_at, started_at=row.started_at,
                  finished_at=row.finished_at, error=row.error, events=count,
                  metrics=last.metrics if last else None,
                  result=row.result if with_result else None)


@router.post("/runs", status_code=202, response_model=RunOut, responses=_ERRORS)
def start_run(body: RunIn, ctx: ContextDep) -> RunOut:
    """Queue a learning run; it starts when a worker is free.

    ``config`` holds the experiment's config fields, nested as the experiment's schema shows
    (``{"ilc": {"eta": 0.1}}``; dotted keys like ``"ilc.eta"`` work too). Every field has
    bounds; a value outside them is refused with a 422 naming the field and the bound.
    """
    # a new run has no event yet: nothing is read after its commit, so a run that was
    # created is never answered with a store error
    return run_out(ctx, runs.start(ctx, body.experiment, body.config), summary=(0, None))


@router.get("/runs", response_model=list[RunOut])
def list_runs(
    ctx: ContextDep,
    status: Annotated[str | None, Query(max_length=16)] = None,
    limit: Annotated[int, Query(ge=1, le=500)] = 100,
) -> list[RunOut]:
    """Runs, newest first (without their results)."""
    return [run_out(ctx, r, with_result=False) for r in runs.list_runs(ctx, status, limit)]


@router.get("/runs/{run_id}", response_model=RunOut, responses=_ERRORS)
async def get_run(run_id: str, ctx: ContextDep, cache: CacheDep) -> Response:
    """One run: status, metrics so far, and the result when done."""

    def build() -> bytes:
        return run_out(ctx, runs.get_run(ctx, run_id)).model_dump_json().encode()

    return await cache.get(f"run:{run_id}", "run", build)


@router.delete("/runs/{run_id}", response_model=RunOut, responses=_ERRORS)
def cancel_run(run_id: str, ctx: ContextDep) -> RunOut:
    """Cancel a queued or running run (a finished one is returned unchanged)."""
    summary = runs.event_summary(ctx, run_id)  # read before the write: none after its commit
    return run_out(ctx, runs.cancel(ctx, run_id), summary=summary)


MAX_EVENT_ID = 2**53
"""Largest Last-Event-ID taken (a JSON-safe integer; no run gets near it)."""


@router.get("/runs/{run_id}/events", response_class=StreamingResponse, responses={
    200: {"content": {"text/event-stream": {}}, "description": "Server-Sent Events"},
    **problems(404, 422, 429)})
async def run_events(
    run_id: str, streams: StreamsDep,
    last_event_id: Annotated[int | None, Header(alias="Last-Event-ID", ge=0,
                                                le=MAX_EVENT_ID)] = None,
) -> Response:
    """Stream a run's progress as Server-Sent Events.

    One ``progress`` event per ``on_progress`` call, in order (ids are sequence numbers, so a
    client can resume with Last-Event-ID), then one ``end`` event with the final status. 429
    when too many streams are open (``max_open_streams``).
    """
    body = await streams.open(run_id, last_event_id or 0)  # 404 / 429 before the stream starts
    return StreamingResponse(body, media_type="text/event-stream",
                             headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})
