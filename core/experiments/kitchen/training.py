"""Per task: each action's PSM and PHMM from the training recordings, S and c by k-fold CV.

On the training recordings each action gets a PSM (events of its labelled segments) and a
left-right PHMM (the hand's path on those segments, theta = the object position), and the task
a background model (all training frames).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from core.errors import ExperimentError
from core.experiments.kitchen.config import KitchenConfig
from core.experiments.kitchen.data import (
    frame_positions,
    object_position,
    recording_events,
    true_segments,
)
from core.experiments.kitchen.evaluation import evaluate
from core.io import Recording
from core.recognition import ActionModel, Background, train_action_model
from core.semantic.psm import default_n_states

__all__ = ["train_task_models", "cross_validate", "with_phmm"]


def train_task_models(
    train: list[Recording], actions: tuple[str, ...], config: KitchenConfig
) -> dict[str, ActionModel]:
    """Each action's PSM and PHMM from its labelled segments in the training recordings.

    The PSM has the config's phase; its N_s is the config's, or unset by
    :func:`core.semantic.psm.default_n_states` over the action's shortest training segment.
    """
    positions = {r.id: frame_positions(r) for r in train}
    background = Background.fit(np.concatenate(list(positions.values())), config.phmm.covar_reg)
    models = {}
    for action in actions:
        segs = [(r, true_segments(r)[action]) for r in train]
        n_psm = config.psm.n_states or default_n_states(config.psm.phase,
                                                        min(e - s for _, (s, e) in segs))
        models[action] = train_action_model(
            action,
            [recording_events(r)[s:e] for r, (s, e) in segs],
            [positions[r.id][s:e] for r, (s, e) in segs],
            np.stack([object_position(r) for r, _ in segs]),
            background,
            n_psm_states=n_psm,
            psm_phase=config.psm.phase,
            n_phmm_states=config.phmm.n_states,
            length_margin=config.extraction.length_margin,
            n_iter=config.phmm.em_iterations,
            covar_reg=config.phmm.covar_reg,
        )
    if config.extraction.competitors:
        models = {a: replace(m, competitors=tuple(models[b].phmm for b in actions if b != a))
                  for a, m in models.items()}
    return models


def with_phmm(config: KitchenConfig, n_states: int, covar_reg: float) -> KitchenConfig:
    """``config`` with the PHMM's S and c set and cross-validation off."""
    return replace(config, phmm=replace(config.phmm, n_states=n_states, covar_reg=covar_reg),
                   cv=replace(config.cv, folds=0))


def cross_validate(
    train: list[Recording], actions: tuple[str, ...], config: KitchenConfig, seed: tuple[int, ...]
) -> tuple[KitchenConfig, dict[str, float]]:
    """Pick the PHMM's S and c by k-fold CV on the training recordings only.

    Each grid point (``config.cv``) trains on k - 1 folds and extracts (hierarchically) from the
    k-th; the point with the best mean Eq. (76) accuracy wins (ties: the earlier in grid order).

    Args:
        train: the task's training recordings.
        actions: the task's actions.
        config: the grids and every other setting.
        seed: folds are drawn from SeedSequence(seed + (1,)).

    Returns:
        The config with the chosen values (and CV off), and the CV accuracy of every grid point.

    Raises:
        ExperimentError: with fewer than two training recordings.
    """
    if len(train) < 2:
        raise ExperimentError(f"cross-validation needs >= 2 training recordings, got {len(train)}"
                              "; set cv.folds=0")
    rng = np.random.default_rng(np.random.SeedSequence([*seed, 1]))
    folds = np.array_split(rng.permutation(len(train)), min(config.cv.folds, len(train)))
    scores: dict[str, float] = {}
    best, best_acc = config, -1.0
    for n_states in config.cv.phmm_states:
        for reg in config.cv.covar_reg:
            trial = with_phmm(config, n_states, reg)
            acc = []
            for fold in folds:
                held = set(fold.tolist())
                fit = [r for i, r in enumerate(train) if i not in held]
                models = train_task_models(fit, actions, trial)
                acc += [evaluate(models, train[i], trial, ("hierarchical",))[0]
                        .accuracy["hierarchical"] for i in fold]
            scores[f"S={n_states},c={reg:g}"] = float(np.mean(acc))
            if scores[f"S={n_states},c={reg:g}"] > best_acc:
                best, best_acc = trial, scores[f"S={n_states},c={reg:g}"]
    return best, scores
