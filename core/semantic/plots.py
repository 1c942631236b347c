"""Figures of the semantic level: PSM bar charts (Fig. 9-15) and the likelihood matrix (Fig. 16).

Matplotlib's object API only (``matplotlib.figure.Figure``, no pyplot, no display); write them
with :func:`core.figures.save_png`.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure

from core.errors import InvalidData
from core.semantic.cross_validation import CrossTaskResult
from core.semantic.psm import PSM

__all__ = ["confusion_figure", "psm_bar_figure"]


def psm_bar_figure(models: Mapping[str, PSM], title: str | None = None) -> Figure:
    """Bars of P(O_i = 1) per state, one panel per action, as in Fig. 9-15.

    Args:
        models: the actions' PSMs, left to right.
        title: optional figure title (e.g. the task).

    Raises:
        InvalidData: if ``models`` is empty.
    """
    if len(models) == 0:
        raise InvalidData("psm_bar_figure needs at least one model")
    fig = Figure(figsize=(3.2 * len(models), 2.8), layout="constrained")
    axes = fig.subplots(1, len(models), squeeze=False)[0]
    for ax, (name, psm) in zip(axes, models.items(), strict=True):
        states = np.arange(1, psm.n_states + 1)
        ax.bar(states, psm.p_event, color="tab:blue", width=0.8)
        ax.set_ylim(0.0, 1.0)
        ax.set_xticks(states)
        ax.set_xlabel("state")
        ax.set_title(name, fontsize=10)
    axes[0].set_ylabel("P(O = 1)")
    if title is not None:
        fig.suptitle(title)
    return fig


def confusion_figure(result: CrossTaskResult, title: str | None = None) -> Figure:
    """Heat map of mean L* (rows: recordings grouped by action; columns: models), Fig. 16.

    Warmer colours are higher likelihoods; row ticks sit at the middle of each action's group,
    and thin white lines separate the groups.
    """
    m = result.matrix
    fig = Figure(figsize=(1.0 + 0.45 * m.shape[1] + 2.0, 1.5 + 0.03 * m.shape[0] + 3.0),
                 layout="constrained")
    ax = fig.subplots()
    image = ax.imshow(m, aspect="auto", cmap="jet", interpolation="nearest")
    fig.colorbar(image, ax=ax, label="mean log-likelihood [nats]")
    ax.set_xticks(np.arange(len(result.actions)), result.actions, rotation=60, ha="right")
    rows = np.array(result.row_actions)
    centres = [float(np.flatnonzero(rows == a).mean()) for a in result.actions if np.any(rows == a)]
    names = [a for a in result.actions if np.any(rows == a)]
    ax.set_yticks(centres, names)
    for edge in np.flatnonzero(rows[1:] != rows[:-1]):
        ax.axhline(edge + 0.5, color="white", linewidth=0.8)
    ax.set_xlabel("model")
    ax.set_ylabel("recording")
    if title is not None:
        ax.set_title(title)
    return fig
