"""Use cases of models: train one from labelled segments and store it, list, get, recognise."""

from __future__ import annotations

import uuid
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.errors import ApprenticeError, NotFound
from core.models import KINDS, Example, recognize, train_model
from core.semantic import PSM
from server.services.context import Context
from server.store import ModelRow

__all__ = ["KINDS", "train", "list_models", "get_model", "recognize_recording",
           "newest_psms", "psm_confusion", "generation", "examples_of"]


def examples_of(ctx: Context, recording_ids: Sequence[str], action: str) -> list[Example]:
    """Every labelled segment of ``action`` in the given recordings, in the order given.

    Raises:
        NotFound: a recording does not exist, or none has a segment of ``action``.
    """
    found = []
    for rid in recording_ids:
        rec = ctx.library.get(rid)
        found += [Example(rec, s) for s in ctx.store.get_labels(rid) if s.action == action]
    if not found:
        raise NotFound(f"no segment labelled {action!r} in recordings {list(recording_ids)}")
    return found


def train(ctx: Context, kind: str, action: str, recording_ids: Sequence[str],
          params: Mapping[str, Any] | None = None) -> ModelRow:
    """Train a model of ``action`` from its labelled segments and store it.

    Raises:
        NotFound: a recording does not exist, or no segment of ``action`` in them.
        InvalidParameter: a bad kind or parameter.
        InvalidData: a segment without the data the kind needs (named in the message).
    """
    examples = examples_of(ctx, recording_ids, action)
    trained = train_model(kind, examples, dict(params or {}))
    row = ModelRow(id=uuid.uuid4().hex[:12], kind=kind, action=action,
                   recordings=list(recording_ids), params=trained.params,
                   body={**trained.body, "summary": trained.summary})
    return ctx.store.add_model(row)


def generation(ctx: Context) -> tuple[int, int]:
    """Changes so far of (models, labels): a front end redraws when either moves."""
    return ctx.store.generation("models"), ctx.store.generation("recordings")


def list_models(ctx: Context, kind: str | None = None, action: str | None = None
                ) -> list[ModelRow]:
    """The stored models, newest first."""
    return ctx.store.list_models(kind, action)


def get_model(ctx: Context, model_id: str) -> ModelRow:
    """One stored model with its body.

    Raises:
        NotFound: no such model.
    """
    return ctx.store.get_model(model_id)


def recognize_recording(ctx: Context, model_id: str, recording_id: str, *, top: int = 5,
                        min_length: int | None = None, max_length: int | None = None
                        ) -> dict[str, Any]:
    """Likelihood of a recording under a model and its best-scoring segments.

    Raises:
        NotFound: no such model or recording.
        InvalidParameter: the model cannot recognise, bad window lengths, or more windows than
            ``settings.max_windows``.
        InvalidData: the recording lacks what the model reads.
    """
    row = ctx.store.get_model(model_id)
    rec = ctx.library.get(recording_id)
    out = recognize(row.kind, row.body, rec, top=top, min_length=min_length,
                    max_length=max_length, max_windows=ctx.settings.max_windows)
    return {"model": model_id, "recording": recording_id, "action": row.action, **out}


def newest_psms(ctx: Context) -> dict[str, PSM]:
    """The newest PSM of each action (actions sorted)."""
    out: dict[str, PSM] = {}
    for row in ctx.store.list_models(kind="psm"):  # newest first
        if row.action not in out:
            out[row.action] = PSM.from_dict(row.body["psm"])
    return dict(sorted(out.items()))


def psm_confusion(ctx: Context, models: Mapping[str, PSM]) -> NDArray[np.int64]:
    """Confusion of PSMs on the labelled segments (Eq. (15)-(16)).

    Returns:
        (A, A) counts: row = the labelled action, column = the PSM under which the segment's
        events are most likely.
    """
    names = list(models)
    counts = np.zeros((len(names), len(names)), np.int64)
    for rid in sorted(ctx.store.labelled_ids()):
        rec = ctx.library.get(rid)
        if rec.events is None:
            continue
        for seg in ctx.store.get_labels(rid):
            if seg.action not in models:
                continue
            scores = [_score(m, rec.events[seg.start:seg.end]) for m in models.values()]
            counts[names.index(seg.action), int(np.argmax(scores))] += 1
    return counts


def _score(psm: PSM, events: NDArray[np.uint8]) -> float:
    try:
        return float(psm.log_likelihood(events))
    except ApprenticeError:
        return -np.inf
