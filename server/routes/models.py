"""``/api/models``: train from labelled recordings, list, get, recognise."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query

from server.deps import ContextDep
from server.schemas import ModelIn, ModelOut, RecognizeIn, problems
from server.services import ModelRow, models

__all__ = ["router"]

router = APIRouter(tags=["models"])
_ERRORS = problems(404, 422)


def _out(row: ModelRow, with_body: bool) -> ModelOut:
    summary = row.body.get("summary", {})
    body = {k: v for k, v in row.body.items() if k != "summary"} if with_body else None
    return ModelOut(id=row.id, kind=row.kind, action=row.action, recordings=row.recordings,
                    params=row.params, summary=summary, body=body, created_at=row.created_at)


@router.post("/models", status_code=201, response_model=ModelOut, responses=_ERRORS)
def create_model(body: ModelIn, ctx: ContextDep) -> ModelOut:
    """Train a PSM, PHMM, DMP or AL-DMP of one action from its labelled segments."""
    row = models.train(ctx, body.kind, body.action, body.recordings, body.params)
    return _out(row, with_body=True)


@router.get("/models", response_model=list[ModelOut])
def list_models(
    ctx: ContextDep,
    kind: Annotated[str | None, Query(pattern="^(psm|phmm|dmp|aldmp)$")] = None,
    action: Annotated[str | None, Query(max_length=64)] = None,
) -> list[ModelOut]:
    """All models (newest first), without their parameter bodies."""
    return [_out(r, with_body=False) for r in models.list_models(ctx, kind, action)]


@router.get("/models/{model_id}", response_model=ModelOut, responses=_ERRORS)
def get_model(model_id: str, ctx: ContextDep) -> ModelOut:
    """One model with its parameters (for a PSM: counts, N_ex, eps and B)."""
    return _out(models.get_model(ctx, model_id), with_body=True)


@router.post("/models/{model_id}/recognize", responses=_ERRORS)
def recognize_recording(model_id: str, body: RecognizeIn, ctx: ContextDep) -> dict:
    """Likelihood of a recording under the model and the best-scoring segments."""
    return models.recognize_recording(ctx, model_id, body.recording, top=body.top,
                                      min_length=body.min_length, max_length=body.max_length)
