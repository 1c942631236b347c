"""Writing figures: matplotlib's object API (``matplotlib.figure.Figure``, no pyplot, no display).

The figure modules of each package (:mod:`core.semantic.plots`, :mod:`core.trajectory.plots`)
build figures; this module writes them.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from core.errors import StoreError

__all__ = ["save_png"]


def save_png(fig: Figure, path: str | Path, dpi: int = 120) -> Path:
    """Write a figure as PNG (Agg renderer) and return the path.

    Args:
        fig: the figure.
        path: the file to write.
        dpi: resolution [dots per inch].

    Raises:
        StoreError: if the file cannot be written.
    """
    out = Path(path)
    try:
        fig.savefig(out, format="png", dpi=dpi)
    except OSError as exc:
        raise StoreError(f"cannot write the figure to {out}: {exc}") from exc
    return out
