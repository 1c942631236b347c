"""The liquid transfer's figures: Fig. 34 (cost), Fig. 35 (speed over sigma), the durations."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from core.experiments.liquid.result import LiquidResult
from core.learning import PHASE_ILC, PHASE_KNOWLEDGE_BASE, mean_switch_iteration

__all__ = ["plot_liquid"]


def plot_liquid(result: LiquidResult, out_dir: Path) -> list[Path]:
    """Fig. 34 (cost, phases marked), Fig. 35 (speed over sigma), durations (PNG, Agg).

    Args:
        result: a finished run.
        out_dir: folder for the PNGs (created if missing).

    Returns:
        Paths of liquid_cost.png, liquid_speed.png, liquid_duration.png.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / n for n in ("liquid_cost.png", "liquid_speed.png", "liquid_duration.png")]
    _plot_cost(result, paths[0], plt)
    _plot_speed(result, paths[1], plt)
    _plot_duration(result, paths[2], plt)
    return paths


def _mark_phases(ax: Any, result: LiquidResult) -> None:
    """Dashed lines where the phases end (the switch: its mean over the trials that switched)."""
    n_kb = int(np.sum(result.phase[0] == PHASE_KNOWLEDGE_BASE))
    iterations = result.phase.shape[1]
    mean = mean_switch_iteration(result.switch_iteration)
    switch = iterations + 1.0 if mean is None else mean  # None: no trial left the ILC phase
    if n_kb:
        ax.axvline(n_kb + 0.5, ls="--", color="k", lw=1)
    if np.any(result.phase == PHASE_ILC):
        ax.axvline(switch - 0.5, ls="--", color="k", lw=1)
    labels = [(max(n_kb, 1) / 2 + 0.5, "KB"), ((n_kb + switch) / 2, "ILC")]
    if mean is not None:
        labels.append(((switch + iterations) / 2, "RL"))
    for k, (x, label) in enumerate(labels):  # alternate heights: short phases sit side by side
        ax.text(x, 0.99 - 0.06 * (k % 2), label, ha="center", va="top", fontsize=9,
                transform=ax.get_xaxis_transform(),
                bbox={"facecolor": "white", "edgecolor": "none", "pad": 0.5})


def _plot_cost(result: LiquidResult, path: Path, plt: Any) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.2))
    it = np.arange(1, result.cost.shape[1] + 1)
    for key, label in (("cost", "rollout cost"), ("best_cost", "best so far")):
        v = getattr(result, key)
        m, s = v.mean(axis=0), v.std(axis=0)
        line = ax.plot(it, m, label=f"{label} (mean)")[0]
        ax.fill_between(it, m - s, m + s, color=line.get_color(), alpha=0.2)
    ax.axhline(result.initial_cost, ls=":", color="0.4", lw=1, label="demonstration")
    ax.set_xlabel("iteration")
    ax.set_ylabel("cost C")
    ax.set_title(f"Fig. 34: mean +- std over {result.cost.shape[0]} learning trials")
    ax.legend(fontsize=8, loc="center right")
    _mark_phases(ax, result)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_speed(result: LiquidResult, path: Path, plt: Any) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.2))
    colors = plt.cm.viridis(np.linspace(0.0, 0.9, len(result.profile_iterations)))
    for k, (i, col) in enumerate(zip(result.profile_iterations, colors, strict=True)):
        label = "demonstration (iteration 0)" if i == 0 else f"iteration {i}"
        ax.plot(result.profile_sigma, result.profiles[0, k], color=col, label=label)
    ax.plot(result.profile_sigma, result.final_profile[0], "r-", lw=2,
            label=f"learned ({result.final_duration[0]:.2f} s)")
    ax.set_xlabel("normalised arc length sigma")
    ax.set_ylabel("cup speed [m/s]")
    ax.set_title("Fig. 35: speed profile over the path (trial 1)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_duration(result: LiquidResult, path: Path, plt: Any) -> None:
    fig, ax = plt.subplots(figsize=(7, 4.2))
    it = np.arange(1, result.duration.shape[1] + 1)
    for s in range(result.duration.shape[0]):
        ax.plot(it, result.duration[s], "-", color="0.7", lw=0.8)
        wet = result.spilled[s]
        ax.plot(it[wet], result.duration[s, wet], "x", color="tab:red", ms=4)
    ax.plot(it, result.duration.mean(axis=0), "k-", lw=1.5, label="mean")
    ax.plot([], [], "x", color="tab:red", label="spilled")
    ax.axhline(result.initial_duration, ls=":", color="0.4", label="demonstration")
    ax.set_yscale("log")
    ax.set_xlabel("iteration")
    ax.set_ylabel("duration of the rollout [s]")
    ax.legend(fontsize=8)
    _mark_phases(ax, result)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
