"""Figures of the movement primitives: the DMP (thesis Fig. 4) and the AL-DMP (Fig. 5).

Matplotlib's object API only (``matplotlib.figure.Figure``, no pyplot, no display); PNG files
are written through the Agg renderer. Colours follow the thesis: the demonstration black and
dotted, the reproduction red and solid. Lines that tests read back carry a ``gid``:
"demo", "reproduction", "phase", "forcing", "component", "speed".

Layout of both figures (rows):
1. positions per DOF against time, and the first two DOFs against each other (the Cartesian
   view; with one DOF, y against the phase x);
2. DMP: acceleration, velocity, phase x(t). AL-DMP: speed profile sigma_dot(t) with its
   weighted basis functions, and the warped phase x(t) beside the plain exp(-alpha_x t / T);
3. the forcing term f of each shown DOF (dashed) with its weighted basis functions
   w_i psi_i x / sum psi (solid, thin), whose sum is f, against time (DMP) or sigma (AL-DMP).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from core.errors import InvalidParameter
from core.figures import save_png
from core.trajectory.aldmp import ALDMP, arc_length
from core.trajectory.checks import check_demo
from core.trajectory.dmp import DMP
from core.trajectory.integration import Rollout

__all__ = ["aldmp_figure", "dmp_figure", "plot_aldmp", "plot_dmp"]

# line styles as keyword arguments of Axes.plot (Any: matplotlib types each keyword apart)
_DEMO: dict[str, Any] = {"color": "black", "linestyle": ":", "linewidth": 1.5}
_REPRO: dict[str, Any] = {"color": "tab:red", "linewidth": 1.2}
_THIN: dict[str, Any] = {"linewidth": 0.6, "alpha": 0.7}


def dmp_figure(dmp: DMP, demo_t: np.ndarray, demo_y: np.ndarray,
               dofs: tuple[int, ...] | None = None) -> tuple[Figure, Rollout]:
    """Fig. 4: a DMP's reproduction of its demonstration, its state and its forcing terms.

    Args:
        dmp: the fitted DMP (D DOFs).
        demo_t: (T,) time of the demonstration [s].
        demo_y: (T, D) demonstrated positions.
        dofs: DOFs that get a forcing panel (default the first min(D, 3)).

    Returns:
        The figure (5 + len(dofs) axes) and the rollout it shows (on the demonstration's
        mean time step, up to its duration).

    Raises:
        InvalidData, ShapeMismatch: bad demonstration.
        InvalidParameter: a DOF index out of range.
    """
    t, y = _demo(demo_t, demo_y, dmp.start.size)
    shown = _dofs(dofs, y.shape[1])
    r = dmp.rollout(float(t[-1] - t[0]) / (t.size - 1), float(t[-1] - t[0]))
    rt = r.t + t[0]
    fig, top, mid, bottom = _layout(3, len(shown))
    _positions(top, t, y, rt, r.position[0], r.phase[0])
    yd = np.gradient(y, t, axis=0)
    ydd = np.gradient(yd, t, axis=0)
    for ax, demo, repro, name in ((mid[0], ydd, r.acceleration[0], "acceleration [1/s^2]"),
                                  (mid[1], yd, r.velocity[0], "velocity [1/s]")):
        ax.plot(t, demo, gid="demo", **_DEMO)
        ax.plot(rt, repro, gid="reproduction", **_REPRO)
        ax.set(xlabel="t [s]", ylabel=name)
    mid[2].plot(rt, r.phase[0], gid="phase", **_REPRO)
    mid[2].set(xlabel="t [s]", ylabel="phase x", ylim=(0.0, 1.05))
    feats = dmp.basis.features(r.phase[0])
    for ax, j in zip(bottom, shown, strict=True):
        _forcing(ax, rt, feats, dmp.weights[j], f"f_{j}", "t [s]")
    return fig, r


def aldmp_figure(model: ALDMP, demo_t: np.ndarray, demo_y: np.ndarray,
                 dofs: tuple[int, ...] | None = None) -> tuple[Figure, Rollout]:
    """Fig. 5: an AL-DMP's reproduction, speed profile, warped phase and forcing terms.

    Args:
        model: the fitted AL-DMP (D DOFs).
        demo_t: (T,) time of the demonstration [s].
        demo_y: (T, D) demonstrated positions.
        dofs: DOFs that get a forcing panel (default the first min(D, 3)).

    Returns:
        The figure (4 + len(dofs) axes) and the rollout it shows (on the demonstration's mean
        time step, up to the model's duration).

    Raises:
        InvalidData, ShapeMismatch: bad demonstration (including a zero-length path).
        InvalidParameter: a DOF index out of range.
    """
    t, y = _demo(demo_t, demo_y, model.start.size)
    shown = _dofs(dofs, y.shape[1])
    r = model.rollout(float(t[-1] - t[0]) / (t.size - 1))
    rt = r.t + t[0]
    fig, top, mid, bottom = _layout(2, len(shown))
    _positions(top, t, y, rt, r.position[0], r.phase[0])
    speed, sigma, length = arc_length(t, y)
    ax = mid[0]
    ax.plot(t, speed / length, gid="demo", **_DEMO)
    sd = model.sigma_dot(r.phase[0])
    ax.plot(rt, sd, linestyle="--", gid="speed", color=_REPRO["color"])
    comp = model.speed_basis.features(r.phase[0]) * model.speed_weights
    ax.plot(rt, comp, gid="component", **_THIN)
    ax.set(xlabel="t [s]", ylabel="sigma_dot [1/s]",
           title="sigma_dot (dashed); thin: v_i psi_i x / sum psi, summing to sigma_dot - 1")
    ax.title.set_fontsize(9)
    ax = mid[1]
    ax.plot(rt, r.phase[0], gid="phase", **_REPRO)
    plain = np.exp(-model.gains.alpha_x * (rt - t[0]) / float(r.duration[0]))
    ax.plot(rt, plain, color="grey", linewidth=0.8, label="exp(-alpha_x t / T)")
    ax.legend(fontsize=7)
    ax.set(xlabel="t [s]", ylabel="phase x", ylim=(0.0, 1.05))
    s = np.linspace(0.0, 1.0, 400)
    feats = model.basis.features(np.exp(-model.gains.alpha_x * s))
    for ax, j in zip(bottom, shown, strict=True):
        _forcing(ax, s, feats, model.weights[j], f"f_{j}", "sigma (normalised arc length)")
    return fig, r


def plot_dmp(dmp: DMP, demo_t: np.ndarray, demo_y: np.ndarray, path: str | Path,
             dofs: tuple[int, ...] | None = None) -> Path:
    """Write :func:`dmp_figure` as PNG and return the path.

    Raises:
        StoreError: the file cannot be written; see :func:`dmp_figure` for the rest.
    """
    return save_png(dmp_figure(dmp, demo_t, demo_y, dofs)[0], path, dpi=110)


def plot_aldmp(model: ALDMP, demo_t: np.ndarray, demo_y: np.ndarray, path: str | Path,
               dofs: tuple[int, ...] | None = None) -> Path:
    """Write :func:`aldmp_figure` as PNG and return the path.

    Raises:
        StoreError: the file cannot be written; see :func:`aldmp_figure` for the rest.
    """
    return save_png(aldmp_figure(model, demo_t, demo_y, dofs)[0], path, dpi=110)


# ---------------------------------------------------------------- pieces
def _demo(t: np.ndarray, y: np.ndarray, d: int) -> tuple[np.ndarray, np.ndarray]:
    t, y = check_demo(t, y, 3)
    if y.shape[1] != d:
        raise InvalidParameter(f"the demonstration has {y.shape[1]} DOFs, the model {d}")
    return t, y


def _dofs(dofs: tuple[int, ...] | None, d: int) -> tuple[int, ...]:
    shown = tuple(range(min(d, 3))) if dofs is None else tuple(dofs)
    if not shown or any(not 0 <= j < d for j in shown):
        raise InvalidParameter(f"dofs must be a non-empty tuple of indices in [0, {d}), "
                               f"got {dofs!r}")
    return shown


def _layout(n_mid: int, n_bottom: int) -> tuple[Figure, list[Axes], list[Axes], list[Axes]]:
    """Three rows: 2 top axes (2:1 wide), n_mid middle, n_bottom bottom."""
    cols = int(np.lcm.reduce([2 * 3, n_mid, n_bottom]))
    fig = Figure(figsize=(11, 9), layout="constrained")
    grid = fig.add_gridspec(3, cols)
    top = [fig.add_subplot(grid[0, : 2 * cols // 3]), fig.add_subplot(grid[0, 2 * cols // 3:])]
    mid = [fig.add_subplot(grid[1, i * cols // n_mid:(i + 1) * cols // n_mid])
           for i in range(n_mid)]
    bottom = [fig.add_subplot(grid[2, i * cols // n_bottom:(i + 1) * cols // n_bottom])
              for i in range(n_bottom)]
    return fig, top, mid, bottom


def _positions(axes: list[Axes], t: np.ndarray, y: np.ndarray, rt: np.ndarray,
               ry: np.ndarray, rx: np.ndarray) -> None:
    """Top row: DOFs against time, and DOF 1 against DOF 0 (y against x for one DOF)."""
    ax = axes[0]
    ax.plot(t, y, gid="demo", **_DEMO)
    ax.plot(rt, ry, gid="reproduction", **_REPRO)
    ax.set(xlabel="t [s]", ylabel="y", title="demonstration (black, dotted), reproduction (red)")
    ax = axes[1]
    if y.shape[1] >= 2:
        ax.plot(y[:, 0], y[:, 1], gid="demo", **_DEMO)
        ax.plot(ry[:, 0], ry[:, 1], gid="reproduction", **_REPRO)
        ax.set(xlabel="y_0", ylabel="y_1", aspect="equal", adjustable="datalim")
    else:
        ax.plot(rx, ry[:, 0], gid="reproduction", **_REPRO)
        ax.set(xlabel="phase x", ylabel="y_0")


def _forcing(ax: Axes, u: np.ndarray, feats: np.ndarray, w: np.ndarray, name: str,
             xlabel: str) -> None:
    """Forcing f = feats @ w (dashed) and its weighted basis functions (thin, solid)."""
    comp = feats * w
    ax.plot(u, comp, gid="component", **_THIN)
    ax.plot(u, comp.sum(axis=1), linestyle="--", color="black", linewidth=1.4, gid="forcing")
    ax.set(xlabel=xlabel, ylabel=name)
