"""Each action extracted three ways from a held-out recording, scored (thesis 4.1.3-4.1.4).

- hierarchical: the PSM's best windows, then the PHMM (:func:`core.recognition.extract_action`);
- PSM only: the PSM's best window;
- PHMM only: the best PHMM score over every window;

scored by the accuracy of Eq. (76) and by the edit score and F1@{10, 25, 50}. Fig. 17
(trajectory confusion): every held-out action segment (cut at its true labels) scored by all
PHMMs, as the per-sample log-likelihood, with the segment's own recording's theta.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from functools import partial

import numpy as np
from numpy.typing import NDArray

from core.experiments.kitchen.config import KitchenConfig
from core.experiments.kitchen.data import (
    frame_positions,
    object_position,
    recording_events,
    true_segments,
)
from core.experiments.kitchen.results import METHODS, RecordingOutcome
from core.io import Recording
from core.recognition import (
    ActionModel,
    Extraction,
    extract_action,
    extract_phmm_only,
    extract_psm_only,
    recording_accuracy,
    segmental_scores,
)

__all__ = ["evaluate", "confusion"]


def _timed(fn: Callable[[], Extraction]) -> tuple[Extraction, float]:
    t0 = time.perf_counter()
    out = fn()
    return out, 1e3 * (time.perf_counter() - t0)


def _extract_all(
    models: dict[str, ActionModel],
    rec: Recording,
    x: NDArray,
    config: KitchenConfig,
    methods: tuple[str, ...],
) -> tuple[dict[str, dict[str, Extraction]], dict[str, float]]:
    found: dict[str, dict[str, Extraction]] = {m: {} for m in methods}
    ms = dict.fromkeys(methods, 0.0)
    events, theta = recording_events(rec), object_position(rec)
    ex = config.extraction
    calls: dict[str, Callable[[ActionModel], Extraction]] = {
        "hierarchical": lambda m: extract_action(m, events, x, theta, ex.n_hypotheses, ex.score,
                                                 ex.selection, ex.refine),
        "psm_only": lambda m: extract_psm_only(m, events, x),
        "phmm_only": lambda m: extract_phmm_only(m, events, x, theta, ex.score),
    }
    for action, model in models.items():
        for method in methods:
            found[method][action], dt = _timed(partial(calls[method], model))
            ms[method] += dt / len(models)
    return found, ms


def evaluate(
    models: dict[str, ActionModel],
    rec: Recording,
    config: KitchenConfig,
    methods: tuple[str, ...] = METHODS,
) -> tuple[RecordingOutcome, dict[str, dict[str, Extraction]]]:
    """Every action of ``models`` extracted from ``rec`` by each of ``methods``, scored.

    Returns:
        The outcome, and method -> action -> the extraction.
    """
    x = frame_positions(rec)
    truth = true_segments(rec)
    found, ms = _extract_all(models, rec, x, config, methods)
    bounds = {m: {a: (f.start, f.end) for a, f in found[m].items()} for m in methods}
    true = [(a, s, e) for a, (s, e) in truth.items()]
    outcome = RecordingOutcome(
        id=rec.id,
        n_frames=rec.frame_count,
        truth=truth,
        found=bounds,
        accuracy={m: recording_accuracy(bounds[m], truth, rec.frame_count) for m in methods},
        segmental={m: segmental_scores([(a, s, e) for a, (s, e) in bounds[m].items()],
                                       true).to_dict() for m in methods},
        milliseconds=ms,
    )
    return outcome, found


def confusion(
    all_models: dict[str, dict[str, ActionModel]], tests: dict[str, list[Recording]]
) -> tuple[NDArray[np.float64], list[str], list[str]]:
    """Fig. 17: (segments, models) per-sample log-likelihoods, row and column names."""
    columns = [(t, a) for t, models in all_models.items() for a in models]
    rows, values = [], []
    for task, recs in tests.items():
        for rec in recs:
            x = frame_positions(rec)
            theta = object_position(rec)
            for action, (s, e) in true_segments(rec).items():
                rows.append(f"{task}/{action}")
                values.append([all_models[t][a].phmm.log_likelihood(x[s:e], theta) / (e - s)
                               for t, a in columns])
    return np.array(values), rows, [f"{t}/{a}" for t, a in columns]
