"""Use cases of extractions: find known actions in a recording with the user's trained models.

An extraction names a recording and the actions to find, either as model ids (a PSM and a PHMM
of each action) or as action names (the newest PSM and PHMM of each). Everything is checked
before the job is queued (an unknown recording or model is NotFound, a bad pairing or option
InvalidData / InvalidParameter); the search itself (:func:`core.models.extract_actions`) runs
as a job of the server's job table (:mod:`server.jobs`), with one progress event per action.
Found segments are suggestions: the studio turns an accepted one into a label with
:func:`server.services.labels.set_labels`, like a typed one.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

from core.config import config_to_dict
from core.errors import InvalidData, InvalidParameter, NotFound
from core.io import Recording
from core.models import ActionPair, check_options, extract_actions, prepare_extraction
from server.jobs import Job
from server.services.context import Context
from server.store import ModelRow

__all__ = ["KIND", "start", "get", "list_extractions", "wait", "cancel", "pairs_for",
           "actions_with_models"]

KIND = "extraction"
_PAIRED = ("psm", "phmm")


def _by_ids(ctx: Context, model_ids: Sequence[str]) -> dict[str, dict[str, ModelRow]]:
    """The given models by action and kind (each must be a PSM or a PHMM)."""
    out: dict[str, dict[str, ModelRow]] = {}
    for mid in model_ids:
        row = ctx.store.get_model(mid)  # NotFound: 404
        if row.kind not in _PAIRED:
            raise InvalidData(f"model {mid!r} is a {row.kind}; an extraction takes PSM and "
                              "PHMM models")
        if row.kind in out.setdefault(row.action, {}):
            raise InvalidData(f"two {row.kind} models of {row.action!r} given: "
                              f"{out[row.action][row.kind].id!r} and {mid!r}; give one")
        out[row.action][row.kind] = row
    return out


def _newest(ctx: Context, actions: Sequence[str]) -> dict[str, dict[str, ModelRow]]:
    """The newest model of each kind of each action, by action and kind."""
    out: dict[str, dict[str, ModelRow]] = {}
    for action in actions:
        for kind in _PAIRED:
            rows = ctx.store.list_models(kind, action)  # newest first
            if not rows:
                raise NotFound(f"no trained {kind} of action {action!r}; train one with "
                               f"POST /api/models {{kind: {kind}, action: {action!r}, ...}}")
            out.setdefault(action, {})[kind] = rows[0]
    return out


def actions_with_models(ctx: Context) -> list[str]:
    """The actions that have both a trained PSM and a trained PHMM, sorted."""
    kinds: dict[str, set[str]] = {}
    for kind in _PAIRED:
        for row in ctx.store.list_models(kind):
            kinds.setdefault(row.action, set()).add(kind)
    return sorted(a for a, k in kinds.items() if k == set(_PAIRED))


def pairs_for(ctx: Context, model_ids: Sequence[str] | None = None,
              actions: Sequence[str] | None = None) -> tuple[list[ActionPair], dict[str, Any]]:
    """The PSM + PHMM pair of each action, and which model ids they are.

    Raises:
        InvalidParameter: neither or both of model_ids and actions, or an empty list.
        NotFound: an unknown model, or an action without a trained PSM or PHMM.
        InvalidData: a model that is neither a PSM nor a PHMM, or an action without both.
    """
    if (model_ids is None) == (actions is None) or not (model_ids or actions):
        raise InvalidParameter("name the actions to find by 'models' (PSM and PHMM ids) or by "
                               "'actions' (names: their newest PSM and PHMM), one of the two")
    rows = _by_ids(ctx, model_ids) if model_ids is not None else _newest(ctx, actions or [])
    pairs, used = [], {}
    for action, kinds in rows.items():
        missing = [k for k in _PAIRED if k not in kinds]
        if missing:
            raise InvalidData(f"action {action!r} needs a PSM and a PHMM; {missing[0]} missing")
        pairs.append(ActionPair(action, kinds["psm"].body, kinds["phmm"].body))
        used[action] = {k: kinds[k].id for k in _PAIRED}
    return pairs, used


def start(ctx: Context, recording_id: str, model_ids: Sequence[str] | None = None,
          actions: Sequence[str] | None = None,
          options: Mapping[str, Any] | None = None) -> Job:
    """Check an extraction and queue it as a job.

    Raises:
        NotFound: no such recording or model, or an action without trained models.
        InvalidParameter: a bad option (named with its bound) or a search over budget.
        InvalidData: models that do not pair up or do not fit the recording.
        QueueFull: too many jobs waiting.
    """
    opts = check_options(options)
    rec = ctx.library.get(recording_id)
    pairs, used = pairs_for(ctx, model_ids, actions)
    models = prepare_extraction(pairs, rec, opts)
    request = {"recording": rec.id, "models": used, "options": config_to_dict(opts)}

    def work(progress: Any) -> dict[str, Any]:
        progress(0, len(models), "")
        found = extract_actions(models, rec, opts, on_progress=progress)
        return _result(rec, found, request)

    return ctx.jobs.submit(KIND, request, work)


def _result(rec: Recording, found: Sequence[Any], request: dict[str, Any]) -> dict[str, Any]:
    return {"recording": rec.id, "frames": rec.frame_count, "fps": rec.fps,
            "theta_estimated": True, "models": request["models"],
            "segments": [f.to_json() for f in found]}


def get(ctx: Context, job_id: str) -> Job:
    """One extraction.

    Raises:
        NotFound: no such extraction.
    """
    job = ctx.jobs.get(job_id)
    if job.kind != KIND:
        raise NotFound(f"extraction {job_id!r} does not exist")
    return job


def list_extractions(ctx: Context) -> list[Job]:
    """The extractions the server remembers, newest first."""
    return ctx.jobs.list(KIND)


def wait(ctx: Context, job_id: str, timeout_s: float, after: int = -1) -> Job:
    """The extraction once it ended or has a progress event after ``after``, or at timeout.

    Raises:
        NotFound: no such extraction.
    """
    get(ctx, job_id)
    return ctx.jobs.wait(job_id, timeout_s, after)


def cancel(ctx: Context, job_id: str) -> Job:
    """Cancel an extraction (one that has ended is returned as it is).

    Raises:
        NotFound: no such extraction.
    """
    get(ctx, job_id)
    return ctx.jobs.cancel(job_id)
