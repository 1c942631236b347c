"""``/api/models``: train from labelled recordings, list, get, recognise."""

from __future__ import annotations

import uuid
from typing import Annotated

from fastapi import APIRouter, Query

from server.deps import LibraryDep
from server.schemas import ModelIn, ModelOut, Problem, RecognizeIn
from server.store import ModelRow
from server.training import recognize, train_model

__all__ = ["router"]

router = APIRouter(tags=["models"])
_ERRORS = {404: {"model": Problem}, 422: {"model": Problem}}


def _out(row: ModelRow, with_body: bool) -> ModelOut:
    summary = row.body.get("summary", {})
    body = {k: v for k, v in row.body.items() if k != "summary"} if with_body else None
    return ModelOut(id=row.id, kind=row.kind, action=row.action, recordings=row.recordings,
                    params=row.params, summary=summary, body=body, created_at=row.created_at)


@router.post("/models", status_code=201, response_model=ModelOut, responses=_ERRORS)
def create_model(body: ModelIn, library: LibraryDep) -> ModelOut:
    """Train a PSM, PHMM, DMP or AL-DMP of one action from its labelled segments."""
    segments = library.labelled_segments(body.recordings, body.action)
    trained = train_model(body.kind, segments, body.params)
    row = ModelRow(id=uuid.uuid4().hex[:12], kind=body.kind, action=body.action,
                   recordings=list(body.recordings), params=trained.params,
                   body={**trained.body, "summary": trained.summary})
    return _out(library.store.add_model(row), with_body=True)


@router.get("/models", response_model=list[ModelOut])
def list_models(
    library: LibraryDep,
    kind: Annotated[str | None, Query(pattern="^(psm|phmm|dmp|aldmp)$")] = None,
    action: Annotated[str | None, Query(max_length=64)] = None,
) -> list[ModelOut]:
    """All models (newest first), without their parameter bodies."""
    return [_out(r, with_body=False) for r in library.store.list_models(kind, action)]


@router.get("/models/{model_id}", response_model=ModelOut, responses=_ERRORS)
def get_model(model_id: str, library: LibraryDep) -> ModelOut:
    """One model with its parameters (for a PSM: counts, N_ex, eps and B)."""
    return _out(library.store.get_model(model_id), with_body=True)


@router.post("/models/{model_id}/recognize", responses=_ERRORS)
def recognize_recording(model_id: str, body: RecognizeIn, library: LibraryDep) -> dict:
    """Likelihood of a recording under the model and the best-scoring segments."""
    row = library.store.get_model(model_id)
    rec = library.get(body.recording)
    out = recognize(row.kind, row.body, rec, top=body.top, min_length=body.min_length,
                    max_length=body.max_length)
    return {"model": model_id, "recording": body.recording, "action": row.action, **out}
