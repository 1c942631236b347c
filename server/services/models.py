"""Use cases of models: train one from labelled segments and store it, list, get, recognise.

:func:`psm_held_out_confusion` scores PSMs on recordings they were not trained on: the
labelled recordings are split (a seeded permutation), a PSM of each action is trained on one
part with the settings of the action's newest stored PSM (its phase mapping included: a PSM
stored before the mapping existed is uniform), and each labelled segment of the other part goes
to the PSM under which its events are most likely (Eq. (15)-(16)), each PSM phasing the segment
by its own mapping (an arc-length PSM reads the segment's hand path on the frame clock; it
cannot score a segment of a recording without a trajectory, which it ranks last).
"""

from __future__ import annotations

import math
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from core.errors import ApprenticeError, InvalidData, InvalidParameter, NotFound
from core.io import Recording, Segment
from core.models import KINDS, Example, frame_positions, recognize, train_model
from core.semantic import PSM
from server.services.context import Context
from server.store import ModelRow

__all__ = ["KINDS", "train", "list_models", "get_model", "recognize_recording",
           "newest_psms", "psm_held_out_confusion", "HeldOutConfusion",
           "HELD_OUT_FRACTION", "generation", "examples_of"]

HELD_OUT_FRACTION = 0.3
"""The share of the labelled recordings (with events) a held-out confusion scores on."""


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
            ``settings.max_windows`` (window samples than ``settings.max_window_samples``).
        InvalidData: the recording lacks what the model reads.
    """
    row = ctx.store.get_model(model_id)
    rec = ctx.library.get(recording_id)
    out = recognize(row.kind, row.body, rec, top=top, min_length=min_length,
                    max_length=max_length, max_windows=ctx.settings.max_windows,
                    max_window_samples=ctx.settings.max_window_samples)
    return {"model": model_id, "recording": recording_id, "action": row.action, **out}


def newest_psms(ctx: Context) -> dict[str, PSM]:
    """The newest PSM of each action (actions sorted)."""
    return {action: PSM.from_dict(row.body["psm"])
            for action, row in _newest_psm_rows(ctx).items()}


@dataclass(frozen=True)
class HeldOutConfusion:
    """PSMs trained on some labelled recordings, scored on the others.

    Attributes:
        actions: the actions of the rows and columns (those with a PSM trained on the split).
        counts: (A, A) held-out segments: row = the labelled action, column = the PSM under
            which the segment's events are most likely.
        train_ids: the recordings the PSMs were trained on.
        test_ids: the held-out recordings the segments come from.
        left_out: actions with a stored PSM but none trained on the split, and why.
    """

    actions: tuple[str, ...]
    counts: NDArray[np.int64]
    train_ids: tuple[str, ...]
    test_ids: tuple[str, ...]
    left_out: tuple[str, ...]

    @property
    def accuracy(self) -> float:
        """The share of held-out segments on the diagonal (NaN without any)."""
        total = int(self.counts.sum())
        return float(np.trace(self.counts) / total) if total else float("nan")


def psm_held_out_confusion(ctx: Context, rng: np.random.Generator,
                           held_out: float = HELD_OUT_FRACTION) -> HeldOutConfusion:
    """Confusion of PSMs on labelled recordings they were not trained on (module docstring).

    Args:
        ctx: the server.
        rng: draws the split of the labelled recordings with events (sorted by id first).
        held_out: the share of them scored on, in (0, 1); at least one is held out and one
            is trained on.

    Raises:
        InvalidParameter: ``held_out`` outside (0, 1).
        InvalidData: no stored PSM, or fewer than two labelled recordings with events.
    """
    if not 0.0 < held_out < 1.0:
        raise InvalidParameter(f"held_out={held_out!r} must lie in (0, 1)")
    newest = _newest_psm_rows(ctx)
    if not newest:
        raise InvalidData("no PSM is stored: train one in the Models tab or POST /api/models")
    recs = {rid: ctx.library.get(rid) for rid in sorted(ctx.store.labelled_ids())}
    segs = {rid: ctx.store.get_labels(rid) for rid, rec in recs.items() if rec.events is not None}
    ids = sorted(segs)
    if len(ids) < 2:
        raise InvalidData(f"a held-out confusion needs two labelled recordings with events, "
                          f"not {len(ids)}")
    order = [ids[i] for i in rng.permutation(len(ids))]
    n_test = min(len(ids) - 1, max(1, math.ceil(held_out * len(ids))))
    test, train = sorted(order[:n_test]), sorted(order[n_test:])
    psms: dict[str, PSM] = {}
    left_out = []
    for action, row in newest.items():
        examples = [Example(recs[rid], s) for rid in train for s in segs[rid] if s.action == action]
        try:
            if not examples:
                raise NotFound(f"no segment labelled {action!r} in the {len(train)} training "
                               f"recordings")
            params = {**row.params, "phase": PSM.from_dict(row.body["psm"]).phase}
            psms[action] = PSM.from_dict(train_model("psm", examples, params).body["psm"])
        except ApprenticeError as exc:
            left_out.append(f"{action}: {exc}")
    names = list(psms)
    counts = np.zeros((len(names), len(names)), np.int64)
    for rid in test:
        for seg in segs[rid]:
            if seg.action in psms:
                scores = [_score(m, recs[rid], seg) for m in psms.values()]
                counts[names.index(seg.action), int(np.argmax(scores))] += 1
    return HeldOutConfusion(tuple(names), counts, tuple(train), tuple(test), tuple(left_out))


def _newest_psm_rows(ctx: Context) -> dict[str, ModelRow]:
    out: dict[str, ModelRow] = {}
    for row in ctx.store.list_models(kind="psm"):  # newest first
        out.setdefault(row.action, row)
    return dict(sorted(out.items()))


def _score(psm: PSM, rec: Recording, seg: Segment) -> float:
    """L* of the segment's events under the PSM with its own phase; -inf if it cannot score."""
    assert rec.events is not None  # the confusion scores only recordings with events
    try:
        path = None
        if psm.phase == "arc_length" and rec.position is not None:
            path = frame_positions(rec, seg.start, seg.end)
        return float(psm.log_likelihood(rec.events[seg.start:seg.end], path=path))
    except ApprenticeError:
        return -np.inf
