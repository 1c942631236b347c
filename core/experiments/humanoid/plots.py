"""Plots of the humanoid imitation experiment: joints (Fig. 26/29), learning (Fig. 27/28), ZMP."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from core.experiments.humanoid.results import HumanoidResult, MotionResult

__all__ = ["plot_humanoid"]


def plot_humanoid(result: HumanoidResult, out_dir: Path) -> list[Path]:
    """Joint plots (Fig. 26/29), learning curves (Fig. 27/28) and ZMP paths, as PNG files.

    Returns:
        The written paths.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for m in result.motions:
        paths.append(_plot_joints(plt, m, out_dir / f"humanoid_{m.motion}_joints.png"))
        paths.append(_plot_curves(plt, m, out_dir / f"humanoid_{m.motion}_learning.png"))
        paths.append(_plot_zmp(plt, m, out_dir / f"humanoid_{m.motion}_zmp.png"))
    return paths


def _plot_joints(plt: Any, m: MotionResult, path: Path) -> Path:
    fig, axes = plt.subplots(len(m.plot_joints) // 2, 2, figsize=(10, 9), sharex=True)
    for j, ax in enumerate(axes.T.ravel()):
        ax.plot(m.t, m.q_demo[:, j], color="tab:blue", label="tracked (demonstrated)")
        ax.plot(m.t, m.q_balanced[:, j], color="tab:green", label="balanced transfer")
        ax.plot(m.t, m.q_learned[:, j], color="tab:red", label="learned DMP")
        ax.set_ylabel(f"{m.plot_joints[j].replace('_joint', '')} [rad]", fontsize=7)
    axes[0, 0].legend(fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    fig.suptitle(f"{m.motion}: demonstrated, balanced and learned joints")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_curves(plt: Any, m: MotionResult, path: Path) -> Path:
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
    it = np.arange(len(m.curve))
    a.plot(it, [c.delta_zmp for c in m.curve], "o-", ms=3)
    a.axhline(m.balanced.delta_zmp, color="tab:green", ls="--", label="balanced transfer")
    a.set(xlabel="iteration", ylabel="Delta_ZMP [m^2]", title="ZMP error (65)")
    b.plot(it, [c.delta_d for c in m.curve], "o-", ms=3, color="tab:red")
    b.axhline(m.balanced.delta_d, color="tab:green", ls="--", label="balanced transfer")
    b.set(xlabel="iteration", ylabel="Delta_d [rad^2]", title="trajectory error (66)")
    a.legend(fontsize=7)
    fig.suptitle(f"{m.motion}: PoWER, lambda = {m.zmp_weight}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _plot_zmp(plt: Any, m: MotionResult, path: Path) -> Path:
    fig, ax = plt.subplots(figsize=(5, 5))
    poly = np.vstack([m.polygon, m.polygon[:1]])
    ax.plot(poly[:, 0], poly[:, 1], "k-", label="support polygon")
    ax.plot(*m.msp, "k+", ms=12, label="MSP")
    ax.plot(m.zmp_direct[:, 0], m.zmp_direct[:, 1], ".", ms=3, color="tab:orange",
            label="direct copy")
    ax.plot(m.zmp_balanced[:, 0], m.zmp_balanced[:, 1], ".", ms=3, color="tab:green",
            label="balanced")
    ax.set(xlabel="x [m]", ylabel="y [m]", title=f"{m.motion}: pendulum ZMP (55)-(57)")
    ax.set_aspect("equal")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
