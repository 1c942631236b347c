"""``/api/extractions``: find known actions in a recording (a job), poll it, stream progress."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import APIRouter, Depends, Header, Request, Response
from fastapi.sse import EventSourceResponse, ServerSentEvent

from server.deps import ContextDep
from server.schemas import ExtractionIn, ExtractionOut, ExtractionProgress, problems
from server.services import Job, extractions

__all__ = ["router", "extraction_out"]

router = APIRouter(tags=["extractions"])
_ERRORS = problems(404, 422, 429)
_POLL_S = 1.0


def extraction_out(job: Job) -> ExtractionOut:
    """An extraction job as the API shows it."""
    last = job.progress[-1] if job.progress else None
    progress = None if last is None else ExtractionProgress(seq=last.seq, done=last.done,
                                                            total=last.total, action=last.what)
    return ExtractionOut(id=job.id, status=job.status, recording=job.request["recording"],
                         models=job.request["models"], options=job.request["options"],
                         created_at=job.created_at, started_at=job.started_at,
                         finished_at=job.finished_at, progress=progress, error=job.error,
                         result=job.result)


@router.post("/extractions", status_code=202, response_model=ExtractionOut, responses=_ERRORS)
async def start_extraction(body: ExtractionIn, ctx: ContextDep, response: Response
                           ) -> ExtractionOut:
    """Find each action's best segment in a recording with its trained PSM and PHMM.

    The PSM scores every window of the events (lengths bounded by the training segments'),
    the best ``n_hypotheses`` go to the PHMM over the hand path, each at its own object
    position theta estimated by the PHMM's EM (never read from the recording). The search runs
    as a job: the answer (202) has its id and status; poll ``GET /api/extractions/{id}`` or
    follow ``/events``. With ``wait_s`` the answer waits that long for the result.
    """
    job = await asyncio.to_thread(extractions.start, ctx, body.recording, body.models,
                                  body.actions, body.options)
    if body.wait_s > 0:
        job = await asyncio.to_thread(extractions.wait, ctx, job.id, body.wait_s)
    response.headers["Location"] = f"/api/extractions/{job.id}"
    return extraction_out(job)


@router.get("/extractions", response_model=list[ExtractionOut])
def list_extractions(ctx: ContextDep) -> list[ExtractionOut]:
    """The extractions the server remembers (newest first), without their results."""
    return [extraction_out(j).model_copy(update={"result": None})
            for j in extractions.list_extractions(ctx)]


@router.get("/extractions/{job_id}", response_model=ExtractionOut, responses=_ERRORS)
def get_extraction(job_id: str, ctx: ContextDep) -> ExtractionOut:
    """One extraction: status, progress, and the found segments when done."""
    return extraction_out(extractions.get(ctx, job_id))


@router.delete("/extractions/{job_id}", response_model=ExtractionOut, responses=_ERRORS)
def cancel_extraction(job_id: str, ctx: ContextDep) -> ExtractionOut:
    """Cancel a waiting or running extraction (one that has ended is returned unchanged)."""
    return extraction_out(extractions.cancel(ctx, job_id))


def _existing(job_id: str, ctx: ContextDep) -> Job:
    return extractions.get(ctx, job_id)


@router.get("/extractions/{job_id}/events", response_class=EventSourceResponse,
            responses=_ERRORS)
async def extraction_events(
    job: Annotated[Job, Depends(_existing)], request: Request, ctx: ContextDep,
    last_event_id: Annotated[int | None, Header(alias="Last-Event-ID", ge=0)] = None,
) -> AsyncIterator[ServerSentEvent]:
    """Stream an extraction's progress as Server-Sent Events.

    One ``progress`` event per action searched (ids are sequence numbers, so a client can
    resume with Last-Event-ID), then one ``end`` event with the final status.
    """
    seen = last_event_id or 0
    job_id = job.id
    while True:
        current = await asyncio.to_thread(extractions.wait, ctx, job_id, _POLL_S, seen)
        for event in current.progress:
            if event.seq > seen:
                seen = event.seq
                yield ServerSentEvent(event="progress", id=str(event.seq),
                                      data={"done": event.done, "total": event.total,
                                            "action": event.what})
        if current.final:
            yield ServerSentEvent(event="end", data={"status": current.status,
                                                     "error": current.error, "events": seen})
            return
        if await request.is_disconnected():
            return
