"""Hierarchical extraction of a known action from a long recording (thesis 4.1.4, Fig. 18).

For a recording of T samples (events E (T,) and hand positions X (T, D) on one clock, the
object's position theta (P,)) and one action's models (:mod:`core.recognition.action_models`):

1. the action's PSM scores every window [s, e) with min_length <= e - s <= max_length
   (:func:`core.semantic.subsequence.score_subsequences`, Eq. (15)), with its own phase
   mapping (an arc-length PSM phases each window by the hand path over it,
   :func:`core.semantic.path_windows.score_path_windows`);
2. the ``n_hypotheses`` (30 in the thesis) best windows go to the action's PHMM
   (:mod:`core.recognition.hypotheses`);
3. the window with the best length-fair PHMM score (:mod:`core.recognition.scoring`) is the
   extracted action, optionally refined in its one-bin neighbourhood
   (:mod:`core.recognition.refinement`).

The PHMM-only baseline computes what the hierarchical method computes for each hypothesis (the
same known theta, emission matrix, length-fair score and end condition), for every window of
allowed length, with the same fast kernel: one scaled table over all starts
(:class:`core.recognition.scoring.Band`, every window from s a prefix of the pass from s), exact
wherever a window could win; :func:`phmm_only_reference` is its log-space reference. Neither
method estimates theta per window: the object position is known per recording, and both return
the same fields (the window, its score, its PHMM log-likelihood read off the score, its PSM
score). So the two differ only in which windows the PHMM sees. With prefixes shared, the PHMM
costs O(S) per (start, length) cell, the same order as the PSM's O(N_s) per window, so the
semantic filter can save at most a constant factor here; against a PHMM that scores each
window on its own (O(L S) per window, as the thesis's evaluation does), it saves a factor of
about L.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.recognition.action_models import ActionModel
from core.recognition.hypotheses import (
    N_HYPOTHESES,
    check_hypotheses,
    psm_hypotheses,
    window_scores,
)
from core.recognition.own_theta import score_at_own_theta, window_log_likelihood
from core.recognition.refinement import refine as refine_window
from core.recognition.scoring import Band, Scorer
from core.recognition.window_likelihoods import all_window_log_likelihoods
from core.semantic.events import check_events
from core.semantic.psm import log_likelihood
from core.semantic.subsequence import SubsequenceScores
from core.trajectory.phmm import PHMM
from core.trajectory.phmm.model import check_theta

__all__ = [
    "KERNELS",
    "REFINE_SPAN",
    "REFINEMENTS",
    "Extraction",
    "check_refine",
    "check_recording",
    "extract_action",
    "extract_phmm_only",
    "extract_psm_only",
    "phmm_only_reference",
]

KERNELS = ("scaled", "log")
REFINE_SPAN = 4
REFINEMENTS = ("none", "winner", "each")
CLIMB_ROUNDS = 4
"""Most rounds of climbing and estimating theta again from one hypothesis (``"each"``)."""
"""The refinement searches within this many max_length of the winner (bounded memory)."""


@dataclass(frozen=True)
class Extraction:
    """One action extracted from one recording.

    Attributes:
        action: the action's name.
        start: first sample of the extracted window.
        end: one past its last sample (half-open).
        score: the winner's length-fair PHMM score [nats / sample], or its PSM L* [nats] for
            the PSM-only baseline.
        hypotheses: the windows the PSM passed on, best first (empty for PHMM-only).
        hypothesis_scores: (K,) the PHMM score of each hypothesis [nats / sample]; NaN for a
            hypothesis the scaled forward could not resolve and that provably scores below
            the winner (:meth:`core.recognition.scoring.Scorer.candidates`).
        theta: (P,) the theta the winner was scored at: the one given, or its own estimate.
        log_likelihood: the winner's PHMM log-likelihood at theta [nats] (NaN for PSM-only);
            with a given theta read off its score (:meth:`Scorer.log_likelihood`), the same
            for the hierarchy and PHMM-only.
        psm_score: the winner's PSM log-likelihood L*, Eq. (15) [nats] (NaN for PSM-only).
    """

    action: str
    start: int
    end: int
    score: float
    hypotheses: SubsequenceScores
    hypothesis_scores: NDArray[np.float64]
    theta: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    log_likelihood: float = float("nan")
    psm_score: float = float("nan")

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe dict (hypotheses as [start, end, psm score, phmm score or None] rows)."""
        rows = [
            [int(s), int(e), float(v), None if np.isnan(p) else float(p)]
            for s, e, v, p in zip(self.hypotheses.starts, self.hypotheses.ends,
                                  self.hypotheses.scores, self.hypothesis_scores, strict=True)
        ]
        return {"action": self.action, "start": self.start, "end": self.end,
                "score": float(self.score), "hypotheses": rows, "theta": self.theta.tolist(),
                "log_likelihood": _finite_or_none(self.log_likelihood),
                "psm_score": _finite_or_none(self.psm_score)}


def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def check_recording(
    events: ArrayLike, positions: ArrayLike, phmm: PHMM
) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
    """Events (T,) and positions (T, D) of one recording, D the PHMM's dimension.

    Raises:
        InvalidData: on bad events; ShapeMismatch: when the positions do not match.
    """
    e = check_events(events)
    x = np.asarray(positions, dtype=np.float64)
    if x.shape != (e.shape[0], phmm.n_dims):
        raise ShapeMismatch(
            f"positions must have shape ({e.shape[0]}, {phmm.n_dims}) to match the events, "
            f"got {x.shape}"
        )
    return e, x


def extract_action(
    model: ActionModel,
    events: ArrayLike,
    positions: ArrayLike,
    theta: ArrayLike | None = None,
    n_hypotheses: int = N_HYPOTHESES,
    score: str = "background",
    selection: str = "distinct",
    refine: bool | str = True,
) -> Extraction:
    """PSM filter, then PHMM: the hierarchical extraction of one action (module docstring).

    Args:
        model: the action's models.
        events: (T,) E(t) of the recording.
        positions: (T, D) hand positions on the same clock [m].
        theta: (P,) the object position [m], or None: each hypothesis is scored at its own
            estimate (:mod:`core.recognition.own_theta`).
        n_hypotheses: how many of the PSM's best windows the PHMM scores.
        score: the length-fair score, one of :data:`SCORES`.
        selection: how the hypotheses are chosen, one of :data:`SELECTIONS`.
        refine: one of :data:`REFINEMENTS`: ``"winner"`` (or True) climbs from the winner
            through one-bin neighbourhoods (:mod:`core.recognition.refinement`, at the
            winner's theta, within :data:`REFINE_SPAN` max_length of it), ``"each"`` climbs
            from every hypothesis (each at its theta, estimated again where the climb stops
            and climbed on, :data:`CLIMB_ROUNDS` rounds at most) and keeps the best end point,
            ``"none"`` (or False) keeps the winner; without a given theta it is then
            estimated again on the refined window.

    Raises:
        InvalidParameter: on bad n_hypotheses or score; ShapeMismatch / InvalidData on bad
        inputs.
    """
    check_hypotheses(n_hypotheses)
    e, x = check_recording(events, positions, model.phmm)
    top = psm_hypotheses(model.psm, e, model.min_length, model.max_length, n_hypotheses,
                         selection, path=x)
    scorer: Scorer | None = None
    if theta is None:
        own = score_at_own_theta(model, x, top.starts, top.ends, score)
        fair = own.fair
        best = int(np.nanargmax(fair))
        th, ll = own.thetas[best], float(own.log_likelihood[best])
    else:
        th = check_theta(theta, model.phmm.n_params)
        scorer = Scorer.build(model, x, th, score)
        fair = scorer.candidates(top.starts, top.ends, np.inf)
        best = int(np.nanargmax(fair))
        ll = float("nan")
    start, end, value = int(top.starts[best]), int(top.ends[best]), float(fair[best])
    how = check_refine(refine)
    if how == "winner":
        known = None if theta is None else scorer  # theta known: the recording's own tables
        start, end, value = _refine_locally(model, x, th, score, start, end, value, known)
    elif how == "each":
        thetas = own.thetas if theta is None else np.broadcast_to(th, (len(top), th.size))
        climbs = [_climb(model, x, thetas[k], theta is None, score, int(top.starts[k]),
                         int(top.ends[k]), -np.inf if np.isnan(v) else float(v))
                  for k, v in enumerate(fair)]
        k = int(np.argmax([c[2] for c in climbs]))
        start, end, value, th = climbs[k]
    if theta is None and how != "none":
        again = score_at_own_theta(model, x, np.array([start]), np.array([end]), score)
        value, ll, th = float(again.fair[0]), float(again.log_likelihood[0]), again.thetas[0]
    if scorer is not None:  # theta known: the winner's likelihood is read off its score
        ll = scorer.log_likelihood(value, start, end)
    if not np.isfinite(ll):
        ll = window_log_likelihood(model, x[start:end], th)
    return Extraction(model.name, start, end, value, top, fair, th, ll,
                      float(log_likelihood(model.psm, e[start:end], path=x[start:end])))


def check_refine(refine: bool | str) -> str:
    """The refinement named by ``refine`` (True: ``"winner"``, False: ``"none"``).

    Raises:
        InvalidParameter: a name not in :data:`REFINEMENTS`.
    """
    if isinstance(refine, bool):
        return "winner" if refine else "none"
    if refine not in REFINEMENTS:
        raise InvalidParameter(f"refine={refine!r} is unknown; allowed: {REFINEMENTS} or a bool")
    return refine


def _climb(model: ActionModel, x: NDArray[np.float64], theta: NDArray[np.float64],
           estimate: bool, score: str, start: int, end: int, value: float
           ) -> tuple[int, int, float, NDArray[np.float64]]:
    """One hypothesis's climb (the refinement from it).

    With ``estimate``, theta is estimated again where the climb stops and the climb resumed
    from there, until the window stays (at most :data:`CLIMB_ROUNDS` rounds).
    """
    for _ in range(CLIMB_ROUNDS if estimate else 1):
        moved = _refine_locally(model, x, theta, score, start, end, value)
        if estimate:
            again = score_at_own_theta(model, x, np.array([moved[0]]), np.array([moved[1]]),
                                       score)
            theta, value = again.thetas[0], float(again.fair[0])
        else:
            value = moved[2]
        if moved[:2] == (start, end):
            break
        start, end = moved[0], moved[1]
    return start, end, value, np.array(theta)


def _refine_locally(model: ActionModel, x: NDArray[np.float64], theta: NDArray[np.float64],
                    score: str, start: int, end: int, value: float,
                    whole: Scorer | None = None) -> tuple[int, int, float]:
    """The refinement on the frames within REFINE_SPAN max_length of the window.

    ``whole``: the recording's tables at this theta when already built (read, not rebuilt).
    """
    lo = max(0, start - REFINE_SPAN * model.max_length)
    hi = min(x.shape[0], end + REFINE_SPAN * model.max_length)
    local = Scorer.build(model, x[lo:hi], theta, score) if whole is None else whole.part(lo, hi)
    s, e, v = refine_window(local, start - lo, end - lo, value)
    return s + lo, e + lo, v


def extract_psm_only(model: ActionModel, events: ArrayLike,
                     positions: ArrayLike | None = None) -> Extraction:
    """Baseline: the window with the best PSM score L* (ties: earlier start, then earlier end).

    ``positions`` (T, D) [m] is the hand path an arc-length PSM phases its windows by.
    """
    e = check_events(events)
    x = None if positions is None else np.asarray(positions, dtype=np.float64)
    top = window_scores(model.psm, e, x, model.min_length, model.max_length).top(1)
    return Extraction(model.name, int(top.starts[0]), int(top.ends[0]), float(top.scores[0]),
                      top, np.full(1, np.nan))


def extract_phmm_only(
    model: ActionModel,
    events: ArrayLike,
    positions: ArrayLike,
    theta: ArrayLike,
    score: str = "background",
    kernel: str = "scaled",
) -> Extraction:
    """Baseline: the best length-fair PHMM score over all windows (no semantic filter).

    Args:
        model: the action's models.
        events: (T,) E(t) of the recording (checked, not used).
        positions: (T, D) hand positions [m].
        theta: (P,) the object position [m].
        score: the length-fair score, one of :data:`SCORES`.
        kernel: ``"scaled"`` (default: the hierarchical method's kernel, one scaled table over
            all starts, exact where a window could win) or ``"log"`` (the log-space batched
            pass per start, :func:`all_window_log_likelihoods`); one of :data:`KERNELS`. Both
            return the same window (tested).

    Raises:
        InvalidParameter: on an unknown score or kernel; InvalidData: if no window fits or
        none has a finite likelihood; ShapeMismatch on bad inputs.
    """
    if kernel not in KERNELS:
        raise InvalidParameter(f"kernel={kernel!r} is unknown; allowed: {KERNELS}")
    e, x = check_recording(events, positions, model.phmm)
    n = x.shape[0]
    if n < model.min_length:
        raise InvalidData(f"the recording has {n} samples, fewer than min_length="
                          f"{model.min_length}")
    th = check_theta(theta, model.phmm.n_params)
    scorer = Scorer.build(model, x, th, score)
    if kernel == "scaled" and scorer.scaled():
        start, end, value = Band(scorer, 0, n - model.min_length).best()
    else:
        start, end, value = phmm_only_reference(scorer)
    if not np.isfinite(value):
        raise InvalidData(f"no window of {model.name!r} has a finite PHMM likelihood")
    empty = SubsequenceScores(np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0))
    return Extraction(model.name, start, end, value, empty, np.zeros(0), th,
                      scorer.log_likelihood(value, start, end),
                      float(log_likelihood(model.psm, e[start:end])))


def phmm_only_reference(scorer: Scorer) -> tuple[int, int, float]:
    """The best window over all windows by the log-space forward (the slow reference)."""
    m = scorer.model
    every = all_window_log_likelihoods(m.phmm, scorer.log_emis, m.min_length, m.max_length,
                                       m.final_state)
    fair = scorer.fair(every.scores, every.starts, every.ends)
    best = int(np.argmax(fair))
    return int(every.starts[best]), int(every.ends[best]), float(fair[best])
