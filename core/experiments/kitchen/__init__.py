"""Kitchen tasks: extract known actions from held-out recordings, PSM -> PHMM (thesis 4.1.3-4.1.4).

Per task the recordings are split (seeded), each action gets a PSM and a PHMM from the training
part, and every held-out recording has each action extracted hierarchically, by the PSM only
and by the PHMM only, scored by Eq. (76), the edit score and F1@k.

Modules: :mod:`.config` (the nested configuration), :mod:`.data` (the recordings on the frame
clock, the split), :mod:`.training` (models, cross-validation), :mod:`.evaluation` (the three
extractions, scores, Fig. 17), :mod:`.run` (:func:`run_kitchen`), :mod:`.results`,
:mod:`.plots`. The record of the data and the figures: docs/experiments/kitchen.md.
"""

from core.experiments.kitchen.config import (
    CvConfig,
    ExtractionConfig,
    KitchenConfig,
    PhmmConfig,
    PsmConfig,
)
from core.experiments.kitchen.data import (
    DEFAULT_RECORDINGS,
    frame_positions,
    load_task_recordings,
    split_recordings,
)
from core.experiments.kitchen.plots import plot_kitchen
from core.experiments.kitchen.results import METHODS, KitchenResult, RecordingOutcome, TaskOutcome
from core.experiments.kitchen.run import run_kitchen
from core.experiments.kitchen.training import cross_validate, train_task_models

__all__ = [
    "METHODS",
    "DEFAULT_RECORDINGS",
    "KitchenConfig",
    "PsmConfig",
    "PhmmConfig",
    "ExtractionConfig",
    "CvConfig",
    "RecordingOutcome",
    "TaskOutcome",
    "KitchenResult",
    "frame_positions",
    "load_task_recordings",
    "split_recordings",
    "train_task_models",
    "cross_validate",
    "run_kitchen",
    "plot_kitchen",
]
