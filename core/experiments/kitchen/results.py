"""What the kitchen experiment returns (frozen, JSON via ``to_dict``)."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["METHODS", "RecordingOutcome", "TaskOutcome", "KitchenResult"]

METHODS = ("hierarchical", "psm_only", "phmm_only")
"""The three ways an action is extracted (:mod:`core.experiments.kitchen.evaluation`)."""


@dataclass(frozen=True)
class RecordingOutcome:
    """The three methods on one held-out recording.

    Attributes:
        id: recording id.
        n_frames: T.
        truth: action -> (start, end) [frames].
        found: method -> action -> (start, end) [frames].
        accuracy: method -> Eq. (76) accuracy of this recording.
        segmental: method -> edit score and F1@k.
        milliseconds: method -> mean time per action [ms].
    """

    id: str
    n_frames: int
    truth: dict[str, tuple[int, int]]
    found: dict[str, dict[str, tuple[int, int]]]
    accuracy: dict[str, float]
    segmental: dict[str, dict[str, float]]
    milliseconds: dict[str, float]


@dataclass(frozen=True)
class TaskOutcome:
    """One task: split, per-recording outcomes, accuracy per method.

    ``chosen`` holds the cross-validated n_phmm_states and covar_reg, ``cv_accuracy`` the
    cross-validation accuracy of every grid point ("S=8,c=1e-05"), both empty without CV.
    """

    task: str
    actions: tuple[str, ...]
    train_ids: tuple[str, ...]
    test_ids: tuple[str, ...]
    recordings: tuple[RecordingOutcome, ...]
    accuracy: dict[str, float]
    chosen: dict[str, float] = field(default_factory=dict)
    cv_accuracy: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class KitchenResult:
    """The experiment's result.

    Attributes:
        config: the configuration, as a nested dict (``core.config.config_to_dict``).
        tasks: one outcome per task.
        accuracy: method -> mean over tasks of the task accuracies.
        milliseconds: method -> mean time per (recording, action) [ms].
        confusion: (n_segments, n_models) per-sample PHMM log-likelihoods (Fig. 17).
        confusion_rows: "task/action" of each held-out segment.
        confusion_columns: "task/action" of each model.
        example: data for Fig. 19: the first test recording's first action, its events and
            hypotheses.
        trajectories: recording id -> (T, 3) hand positions on the frame clock (Fig. 20-24).
    """

    config: dict[str, Any]
    tasks: tuple[TaskOutcome, ...]
    accuracy: dict[str, float]
    milliseconds: dict[str, float]
    confusion: NDArray[np.float64]
    confusion_rows: tuple[str, ...]
    confusion_columns: tuple[str, ...]
    example: dict[str, Any] = field(default_factory=dict)
    trajectories: dict[str, NDArray[np.float64]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe dict (arrays as lists)."""
        return {
            "config": self.config,
            "tasks": [_task_dict(t) for t in self.tasks],
            "accuracy": self.accuracy,
            "milliseconds": self.milliseconds,
            "confusion": self.confusion.tolist(),
            "confusion_rows": list(self.confusion_rows),
            "confusion_columns": list(self.confusion_columns),
            "example": self.example,
            "trajectories": {k: v.tolist() for k, v in self.trajectories.items()},
        }


def _task_dict(task: TaskOutcome) -> dict[str, Any]:
    out = asdict(task)
    out["actions"] = list(task.actions)
    out["train_ids"] = list(task.train_ids)
    out["test_ids"] = list(task.test_ids)
    return out
