"""Find known actions in a recording with trained PSM + PHMM pairs (thesis 4.1.4, Eq. (76)).

Each action comes as a trained PSM and a trained PHMM (model bodies, :mod:`core.models.training`).
:func:`prepare_extraction` builds each action's :class:`core.recognition.ActionModel` (windows
bounded by the training lengths +- ``length_margin``, the PHMM's background g and training
thetas) and checks it against the recording; :func:`extract_actions` runs the hierarchy on the
recording (:func:`core.recognition.extract_action`):
the PSM scores every window of the event stream in bounded chunks (with its own phase
mapping: an arc-length PSM phases each window by the hand path over it), the
``n_hypotheses`` best go to the PHMM over the hand path on the frame clock, each scored at
its own theta estimated by the PHMM's EM (theta is never read from the recording). The
options are a config
(:class:`ExtractionOptions`); by default the 30 best windows that overlap little
(``"distinct"``) each refined by the PHMM, the other actions' PHMMs in the background. The
thesis's own setting is ``selection="top", refine="none", competitors=False``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from core.config import check_config, make_config, param
from core.errors import InvalidData, InvalidParameter
from core.io import Recording
from core.models.frames import CLOCK, frame_positions
from core.recognition import (
    N_HYPOTHESES,
    REFINEMENTS,
    SCORES,
    SELECTIONS,
    ActionModel,
    Background,
    Extraction,
    extract_action,
)
from core.recognition.action_models import length_bounds
from core.semantic import PSM
from core.trajectory.phmm import PHMM

__all__ = ["ExtractionOptions", "ActionPair", "FoundSegment", "MAX_CELLS", "action_model",
           "check_options", "prepare_extraction", "extract_actions"]

MAX_CELLS = 500_000_000
"""Most (start, length) windows one action's PSM may score in one extraction (a budget)."""

ProgressFn = Callable[[int, int, str], None]


@dataclass(frozen=True)
class ExtractionOptions:
    """How the actions are searched (:func:`core.recognition.extract_action`).

    Attributes:
        n_hypotheses: windows the PSM passes to the PHMM (30 in the thesis).
        selection: ``"distinct"`` (non-maximum suppression) or ``"top"`` (the thesis).
        refine: hill-climb over one-PSM-bin neighbourhoods from every hypothesis
            (``"each"``), from the winner only (``"winner"``), or not (``"none"``).
        competitors: mix the other actions' PHMMs into each action's background g.
        score: the length-fair PHMM score, one of ``core.recognition.SCORES``.
        length_margin: windows of [(1 - m) min, (1 + m) max] of the training lengths.
    """

    n_hypotheses: int = param(N_HYPOTHESES, ge=1, le=1000)
    selection: str = param("distinct", choices=SELECTIONS)
    refine: str = param("each", choices=REFINEMENTS)
    competitors: bool = True
    score: str = param("background", choices=SCORES)
    length_margin: float = param(0.25, ge=0.0, lt=1.0)

    def __post_init__(self) -> None:
        check_config(self)


def check_options(options: Mapping[str, Any] | None) -> ExtractionOptions:
    """The options with ``options`` set over the defaults.

    Raises:
        InvalidParameter: an unknown option, a wrong type or a value out of bounds.
    """
    return make_config(ExtractionOptions, dict(options or {}))


@dataclass(frozen=True)
class ActionPair:
    """One action's trained models: the bodies of its PSM and of its PHMM."""

    action: str
    psm: Mapping[str, Any]
    phmm: Mapping[str, Any]


@dataclass(frozen=True)
class FoundSegment:
    """One action found in a recording.

    Attributes:
        action: its name.
        start: first frame.
        end: one past its last frame (half-open, like labels).
        psm_log_likelihood: L* of the window under the PSM, Eq. (15) [nats].
        phmm_log_likelihood: log p(X[start:end] | theta) under the PHMM [nats].
        score: the length-fair score that chose it.
        theta: (P,) theta estimated on the window [m].
    """

    action: str
    start: int
    end: int
    psm_log_likelihood: float
    phmm_log_likelihood: float
    score: float
    theta: tuple[float, ...]

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict."""
        return {"action": self.action, "start": self.start, "end": self.end,
                "psm_log_likelihood": self.psm_log_likelihood,
                "phmm_log_likelihood": self.phmm_log_likelihood, "score": self.score,
                "theta": list(self.theta)}


def _lengths(body: Mapping[str, Any], what: str) -> list[int]:
    lengths = body.get("lengths")
    if not isinstance(lengths, list) or not lengths:
        raise InvalidData(f"the {what} was trained before extraction existed (its body has no "
                          "training lengths); train it again")
    return [int(n) for n in lengths]


def action_model(pair: ActionPair, margin: float) -> ActionModel:
    """The action's models for :func:`core.recognition.extract_action`.

    Raises:
        InvalidData: a body without what extraction needs (lengths, background, thetas, the
            frame clock), or a PSM and PHMM that do not fit each other.
    """
    phmm_body = pair.phmm
    if phmm_body.get("clock") != CLOCK or "background" not in phmm_body:
        raise InvalidData(f"the PHMM of {pair.action!r} was trained before extraction existed "
                          "(not on the frame clock, no background); train it again")
    psm = PSM.from_dict(pair.psm["psm"])
    phmm = PHMM.from_dict(phmm_body["phmm"])
    if phmm.n_params < 1:
        raise InvalidData(f"the PHMM of {pair.action!r} has no theta to estimate (P = 0)")
    lo, hi = length_bounds(_lengths(pair.psm, f"PSM of {pair.action!r}"), psm.n_states, margin)
    thetas = np.asarray(phmm_body.get("thetas", []), dtype=np.float64).reshape(-1, phmm.n_params)
    background = Background.from_dict(phmm_body["background"])
    return ActionModel(pair.action, psm, phmm, lo, hi, background, phmm.topology == "left-right",
                       thetas=thetas)


def _check_recording(rec: Recording, models: Sequence[ActionModel]) -> None:
    if rec.events is None:
        raise InvalidData(f"recording {rec.id!r} has no events: the PSMs read them")
    if rec.position is None:
        raise InvalidData(f"recording {rec.id!r} has no trajectory: the PHMMs read it")
    for m in models:
        if rec.position.shape[1] != m.phmm.n_dims:
            raise InvalidData(f"recording {rec.id!r} has {rec.position.shape[1]}-D positions; "
                              f"the PHMM of {m.name!r} is {m.phmm.n_dims}-D")
        if rec.frame_count < m.min_length:
            raise InvalidData(f"recording {rec.id!r} has {rec.frame_count} frames, fewer than "
                              f"the shortest window of {m.name!r} ({m.min_length})")
        cells = rec.frame_count * (m.max_length - m.min_length + 1)
        if cells > MAX_CELLS:
            raise InvalidParameter(
                f"{m.name!r} would score {cells} windows of recording {rec.id!r} (frames x "
                f"lengths {m.min_length}-{m.max_length}); at most {MAX_CELLS}: shorten the "
                "recording or lower length_margin")


def prepare_extraction(
    pairs: Sequence[ActionPair], rec: Recording, options: ExtractionOptions
) -> list[ActionModel]:
    """Each action's model for the search, after every check (so a job fails before it runs).

    Raises:
        InvalidData: a recording or a model without what the search needs.
        InvalidParameter: no pair, two pairs of one action, or a search over budget.
    """
    if not pairs:
        raise InvalidParameter("no action to find: give at least one PSM + PHMM pair")
    names = [p.action for p in pairs]
    if len(set(names)) != len(names):
        raise InvalidParameter(f"each action once, got {names}")
    models = [action_model(p, options.length_margin) for p in pairs]
    _check_recording(rec, models)
    if options.competitors:
        sizes = {(m.phmm.n_dims, m.phmm.n_params) for m in models}
        if len(sizes) > 1:
            raise InvalidData(f"competitors need PHMMs of one (D, P); these have {sorted(sizes)}")
        models = [replace(m, competitors=tuple(o.phmm for o in models if o is not m))
                  for m in models]
    return models


def extract_actions(
    models: Sequence[ActionModel],
    rec: Recording,
    options: ExtractionOptions = ExtractionOptions(),
    on_progress: ProgressFn | None = None,
) -> list[FoundSegment]:
    """Each action's best window in the recording, by the hierarchy (module docstring).

    Args:
        models: the actions' models, from :func:`prepare_extraction` (it checks them against
            the recording).
        rec: the recording (events and trajectory; its object position is not read).
        options: the search.
        on_progress: called after each action as ``on_progress(done, total, action)``.

    Returns:
        One segment per action, in the order of ``models``.
    """
    if rec.events is None:
        raise InvalidData(f"recording {rec.id!r} has no events: the PSMs read them")
    x = frame_positions(rec)
    out = []
    for k, model in enumerate(models):
        found = extract_action(model, rec.events, x, None, options.n_hypotheses, options.score,
                               options.selection, options.refine)
        out.append(_segment(found))
        if on_progress is not None:
            on_progress(k + 1, len(models), model.name)
    return out


def _segment(found: Extraction) -> FoundSegment:
    return FoundSegment(found.action, found.start, found.end, float(found.psm_score),
                        float(found.log_likelihood), float(found.score),
                        tuple(float(v) for v in found.theta))
