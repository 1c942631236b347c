"""The kitchen experiment as one function: extract known actions from held-out recordings.

For each task (milk, cereal, box, bottle, peg; three actions each) the recordings are split at
random (seeded, ``train_fraction`` of them for training, at least one for testing), the models
are trained on the training part (:mod:`.training`, with the PHMM's S and c cross-validated
there when ``cv.folds`` > 0), and every held-out recording has each action extracted three ways
(:mod:`.evaluation`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from core.config import config_to_dict
from core.experiments.kitchen.config import KitchenConfig
from core.experiments.kitchen.data import (
    frame_positions,
    load_task_recordings,
    recording_events,
    recordings_root,
    split_recordings,
    true_segments,
)
from core.experiments.kitchen.evaluation import confusion, evaluate
from core.experiments.kitchen.results import METHODS, KitchenResult, RecordingOutcome, TaskOutcome
from core.experiments.kitchen.training import cross_validate, train_task_models
from core.io import KITCHEN_TASKS, Recording
from core.recognition import ActionModel, Extraction, extraction_accuracy

__all__ = ["run_kitchen"]

ProgressFn = Callable[[int, dict[str, float]], None]


def _example(rec: Recording, found: Extraction) -> dict[str, Any]:
    return {"recording": rec.id, "action": found.action,
            "events": np.flatnonzero(recording_events(rec)).tolist(),
            "n_frames": rec.frame_count,
            "truth": list(true_segments(rec)[found.action]), "found": [found.start, found.end],
            "hypotheses": found.to_dict()["hypotheses"]}


class _Run:
    """The state shared over the tasks: progress steps, models, test sets, the Fig. 19 example."""

    def __init__(self, config: KitchenConfig, on_progress: ProgressFn | None) -> None:
        self.config, self.on_progress = config, on_progress
        self.step = 0
        self.models: dict[str, dict[str, ActionModel]] = {}
        self.tests: dict[str, list[Recording]] = {}
        self.example: dict[str, Any] = {}

    def task(self, k: int, task: str, root: Path) -> TaskOutcome:
        """Split, (cross-validate,) train and evaluate one task."""
        config = self.config
        recs = load_task_recordings(root, task)
        k_task = KITCHEN_TASKS.index(task)
        rng = np.random.default_rng(np.random.SeedSequence([config.seed, k_task]))
        train, test = split_recordings(recs, config.train_fraction, rng)
        actions = tuple(s.action for s in train[0].labels)
        chosen: KitchenConfig = config  # without CV: the config's own S and c
        cv_scores: dict[str, float] = {}
        if config.cv.folds:
            chosen, cv_scores = cross_validate(train, actions, config, (config.seed, k_task))
        models = train_task_models(train, actions, chosen)
        self.models[task], self.tests[task] = models, test
        per_rec = [self._recording(k, models, rec, chosen, actions[0]) for rec in test]
        accuracy = {m: extraction_accuracy([o.accuracy[m] for o in per_rec]) for m in METHODS}
        picked = {"n_phmm_states": float(chosen.phmm.n_states),
                  "covar_reg": chosen.phmm.covar_reg} if config.cv.folds else {}
        return TaskOutcome(task, actions, tuple(r.id for r in train), tuple(r.id for r in test),
                           tuple(per_rec), accuracy, picked, cv_scores)

    def _recording(self, k: int, models: dict[str, ActionModel], rec: Recording,
                   chosen: KitchenConfig, first_action: str) -> RecordingOutcome:
        outcome, found = evaluate(models, rec, chosen)
        if not self.example:
            self.example = _example(rec, found["hierarchical"][first_action])
        self.step += 1
        if self.on_progress is not None:
            self.on_progress(self.step, {"task": float(k),
                                         "accuracy": outcome.accuracy["hierarchical"]})
        return outcome


def run_kitchen(
    config: KitchenConfig = KitchenConfig(),
    on_progress: ProgressFn | None = None,
) -> KitchenResult:
    """Train per task, extract every action from every held-out recording, score the methods.

    Args:
        config: the configuration.
        on_progress: called after each held-out recording as ``on_progress(step, metrics)``
            with the running hierarchical accuracy; while the run waits for its data set
            (``config.data_wait_s``), as ``on_progress(0, {"data_done", "data_total"})``.

    Raises:
        ExperimentError: if a task has fewer than two recordings.
    """
    root = recordings_root(config.recordings_dir, config.data_wait_s, on_progress)
    run = _Run(config, on_progress)
    outcomes = [run.task(k, task, root) for k, task in enumerate(config.tasks)]
    matrix, rows, columns = confusion(run.models, run.tests)
    all_recs = [o for t in outcomes for o in t.recordings]
    return KitchenResult(
        config=config_to_dict(config),
        tasks=tuple(outcomes),
        accuracy={m: float(np.mean([t.accuracy[m] for t in outcomes])) for m in METHODS},
        milliseconds={m: float(np.mean([o.milliseconds[m] for o in all_recs])) for m in METHODS},
        confusion=matrix,
        confusion_rows=tuple(rows),
        confusion_columns=tuple(columns),
        example=run.example,
        trajectories={r.id: frame_positions(r) for recs in run.tests.values() for r in recs},
    )
