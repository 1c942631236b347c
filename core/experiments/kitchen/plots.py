"""Plots of the kitchen experiment: Fig. 17 (confusion), Fig. 19 (hypotheses), Fig. 20-24."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from core.experiments.kitchen.results import METHODS, KitchenResult, TaskOutcome

__all__ = ["plot_kitchen"]


def plot_kitchen(result: KitchenResult, out_dir: Path) -> list[Path]:
    """Fig. 17 (confusion), Fig. 19 (hypotheses), Fig. 20-24 (segments per task), accuracy.

    Returns:
        The PNG files written.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [_plot_confusion(result, out, plt), _plot_hypotheses(result, out, plt),
             _plot_accuracy(result, out, plt)]
    paths += [_plot_task(result, task, out, plt) for task in result.tasks]
    return paths


def _save(fig: Any, path: Path, plt: Any) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_confusion(result: KitchenResult, out: Path, plt: Any) -> Path:
    cols = list(result.confusion_columns)
    order = np.argsort([cols.index(r) for r in result.confusion_rows], kind="stable")
    rows = np.array(result.confusion_rows)[order]
    values = result.confusion[order]
    shown = np.maximum(values - values.max(axis=1, keepdims=True), -20.0)
    fig, ax = plt.subplots(figsize=(7, 7))
    im = ax.imshow(shown, aspect="auto", cmap="jet", interpolation="nearest")
    ax.set_xticks(range(len(cols)), cols, rotation=90, fontsize=7)
    change = np.flatnonzero(rows[1:] != rows[:-1]) + 1
    for c in change:
        ax.axhline(c - 0.5, color="w", lw=0.5)
    ticks = np.concatenate([[0], change])
    ax.set_yticks(ticks, rows[ticks], fontsize=7)
    fig.colorbar(im, ax=ax, label="log-likelihood per sample minus the row's best [nats]")
    ax.set_title("Fig. 17: held-out action trajectories vs PHMMs")
    return _save(fig, out / "fig17_trajectory_confusion.png", plt)


def _plot_hypotheses(result: KitchenResult, out: Path, plt: Any) -> Path:
    ex = result.example
    fig, ax = plt.subplots(figsize=(8, 4))
    ax.plot(ex["events"], np.zeros(len(ex["events"])), "kx", label="events")
    for k, (s, e, _, _) in enumerate(ex["hypotheses"]):
        ax.plot([s, e], [k + 1, k + 1], "b-", lw=1.5)
    ax.plot(ex["truth"], [-1, -1], "r:", lw=2, label="ground truth")
    ax.plot(ex["found"], [-2, -2], "g-", lw=3, label="extracted")
    ax.set_xlim(0, ex["n_frames"])
    ax.set_xlabel("frame")
    ax.set_ylabel("hypothesis (PSM rank)")
    ax.set_title(f"Fig. 19: hypotheses for '{ex['action']}' in {ex['recording']}")
    ax.legend(loc="upper right", fontsize=8)
    return _save(fig, out / "fig19_hypotheses.png", plt)


def _plot_accuracy(result: KitchenResult, out: Path, plt: Any) -> Path:
    fig, ax = plt.subplots(figsize=(7, 3.5))
    names = [t.task for t in result.tasks]
    for k, method in enumerate(METHODS):
        ax.bar(np.arange(len(names)) + 0.27 * (k - 1), [t.accuracy[method] for t in result.tasks],
               0.27, label=method)
    ax.set_xticks(range(len(names)), names)
    ax.set_ylim(0.5, 1.0)
    ax.set_ylabel("accuracy, Eq. (76)")
    ax.legend(fontsize=8)
    return _save(fig, out / "accuracy.png", plt)


def _plot_task(result: KitchenResult, task: TaskOutcome, out: Path, plt: Any) -> Path:
    n = len(task.recordings)
    cols = min(3, n)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 2.8 * rows), squeeze=False)
    for ax, rec in zip(axes.flat, task.recordings, strict=False):
        x = result.trajectories[rec.id]
        ax.plot(x)
        low = float(x.min()) - 0.05
        for j, action in enumerate(task.actions):
            y = low - 0.04 * (j + 1)
            ax.plot(rec.truth[action], [y, y], "r:", lw=2)
            ax.plot(rec.found["hierarchical"][action], [y - 0.015] * 2, "b-", lw=2)
        ax.set_title(f"{rec.id}: accuracy {rec.accuracy['hierarchical']:.2f}", fontsize=9)
        ax.set_xlabel("frame")
    for ax in axes.flat[n:]:
        ax.axis("off")
    fig.suptitle(f"{task.task}: x, y, z [m]; extracted (blue) vs true (red dotted) segments")
    return _save(fig, out / f"segments_{task.task}.png", plt)
