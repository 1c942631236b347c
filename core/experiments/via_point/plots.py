"""The via-point figures: the arm before and after learning (Fig. 30) and the cost curves."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from core.experiments.via_point.result import ViaPointResult
from core.experiments.via_point.task import ViaPointTask
from core.learning import mean_switch_iteration

__all__ = ["plot_via_point"]


def _draw_arm(ax: Any, task: ViaPointTask, q: np.ndarray, title: str) -> None:
    points = task.arm.replay(q)  # MuJoCo: what the user sees
    for k in range(0, len(points), 5):
        ax.plot(points[k, :, 0], points[k, :, 1], "-", color="0.6", lw=0.8)
    ax.plot(points[0, :, 0], points[0, :, 1], "-o", color="tab:blue", ms=2, lw=1.5)
    ax.plot(points[-1, :, 0], points[-1, :, 1], "-o", color="tab:green", ms=2, lw=1.5)
    ax.plot(points[:, -1, 0], points[:, -1, 1], "-", color="tab:red", lw=1.2, label="tip")
    k = task.via_index
    ax.plot(points[k, -1, 0], points[k, -1, 1], "o", color="tab:red", ms=4)
    vx, vy = task.config.costs.via_point
    ax.plot([vx], [vy], "*", color="k", ms=12, label="via point")
    ax.set_aspect("equal")
    ax.set_title(title)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def plot_via_point(result: ViaPointResult, out_dir: Path) -> list[Path]:
    """Fig. 30: the arm before and after learning, and the cost curves (PNG, matplotlib Agg).

    Args:
        result: a finished run.
        out_dir: folder for the PNGs (created if missing).

    Returns:
        Paths of the written files: via_point_arm.png, via_point_cost.png.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    task = ViaPointTask(result.config)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4.5))
    _draw_arm(axes[0], task, result.q_before, "initial trajectory")
    _draw_arm(axes[1], task, result.q_after, "after learning")
    axes[1].legend(loc="lower left", fontsize=8)
    arm_png = out_dir / "via_point_arm.png"
    fig.tight_layout()
    fig.savefig(arm_png, dpi=120)
    plt.close(fig)
    cost_png = out_dir / "via_point_cost.png"
    _plot_costs(result, cost_png, plt)
    return [arm_png, cost_png]


def _plot_costs(result: ViaPointResult, path: Path, plt: Any) -> None:
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for c in result.curves:
        if not c.policy_cost.size:
            continue
        mean, std = c.policy_cost.mean(axis=0), c.policy_cost.std(axis=0)
        it = np.arange(1, mean.size + 1)
        line = axes[0].plot(it, mean, label=f"{c.method}: policy")[0]
        axes[0].plot(
            it,
            c.best_cost.mean(axis=0),
            ":",
            color=line.get_color(),
            lw=1,
            label=f"{c.method}: best trial so far",
        )
        axes[0].fill_between(
            it, np.maximum(mean - std, mean * 1e-3), mean + std, color=line.get_color(), alpha=0.25
        )
        axes[1].plot(c.rollouts.mean(axis=0), mean, color=line.get_color(), label=c.method)
        switch = mean_switch_iteration(c.switch_iteration)  # over the series that switched
        if c.method == "directed" and switch is not None:
            axes[0].axvline(
                switch,
                ls="--",
                color=line.get_color(),
                lw=1,
                label=f"switch to random (mean {switch:.1f})",
            )
    threshold = result.summary()["threshold"]
    if threshold is not None:
        axes[1].axhline(threshold, ls=":", color="k", lw=1, label="2 x PI2 final cost")
    for ax, xl in zip(axes, ("iteration", "learning rollouts"), strict=True):
        ax.set_yscale("log")
        ax.set_xlabel(xl)
        ax.set_ylabel("cost of the policy")
        ax.legend(fontsize=8)
    axes[0].set_title(f"mean +- std over {result.curves[0].policy_cost.shape[0]} series")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
