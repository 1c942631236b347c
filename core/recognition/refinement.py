"""Refinement of the extracted window (``refine``, an addition to the thesis).

A PSM cannot tell windows apart whose events fall into the same bins, so its best windows come
in tied runs (Fig. 19), and the 30 best may all sit a few samples off the action. After the
PHMM picks the best hypothesis [s, e), it also scores every window whose start and end lie
within one PSM bin, ceil((e - s) / N_s) samples, of s and e (the PSM's resolution), moves to
the best, and repeats until no neighbour scores higher (a hill-climb; the score only rises, so
it stops). Each step scores only that neighbourhood, (2w + 1)^2 windows from 2w + 1 starts,
by one scaled pass over those starts (:meth:`core.recognition.scoring.Scorer.rectangle`).
"""

from __future__ import annotations

import numpy as np

from core.recognition.scoring import Scorer, band_table

__all__ = ["refine", "refine_reference"]


def refine(scorer: Scorer, start: int, end: int, value: float) -> tuple[int, int, float]:
    """Hill-climb over one-PSM-bin neighbourhoods (module docstring).

    Each step scores the neighbours, the (2w + 1)^2 windows whose start and end lie within one
    PSM bin w of the current ones (those of allowed length), as one table
    from one scaled pass over their 2w + 1 starts (:meth:`Scorer.rectangle`, exact for every
    neighbour that could be the best one and beat the current value; one left NaN is never
    chosen) and moves to the best (ties: the earlier start, then the earlier end).
    :func:`refine_reference` is the plain log-space version it is tested against.
    """
    if not scorer.scaled():
        return refine_reference(scorer, start, end, value)
    m, n = scorer.model, len(scorer.log_emis)
    while True:
        w = -(-(end - start) // m.psm.n_states)
        first, end_lo = max(0, start - w), end - w
        near = scorer.rectangle(first, min(n - m.min_length, start + w), end_lo,
                                min(n, end + w), value)
        k = int(np.argmax(np.where(np.isnan(near), -np.inf, near)))
        r, c = divmod(k, near.shape[1])
        if not near[r, c] > value:
            return start, end, value
        start, end, value = first + r, end_lo + c, float(near[r, c])


def refine_reference(
    scorer: Scorer, start: int, end: int, value: float
) -> tuple[int, int, float]:
    """The slow reference of :func:`refine`: log-space batched passes.

    The scores of all windows starting within three bins of the current start come from one
    batched pass (:func:`band_table`); the band is recomputed only when the climb leaves it.
    """
    m, n = scorer.model, len(scorer.log_emis)
    lo = hi = -1
    table = np.zeros((0, 0))
    while True:
        w = -(-(end - start) // m.psm.n_states)
        if start - w < lo or start + w > hi:
            lo, hi = max(0, start - 3 * w), max(0, min(n - m.min_length, start + 3 * w))
            table = band_table(scorer, lo, hi)
        ss, ee = np.meshgrid(np.arange(max(lo, start - w), min(hi, start + w) + 1),
                             np.arange(end - w, end + w + 1), indexing="ij")
        length = ee - ss
        ok = (length >= m.min_length) & (length <= m.max_length) & (ee <= n)
        near = np.where(ok, table[ss - lo, np.clip(length - 1, 0, m.max_length - 1)], -np.inf)
        k = np.unravel_index(int(np.argmax(near)), near.shape)
        if not near[k] > value:
            return start, end, value
        start, end, value = int(ss[k]), int(ee[k]), float(near[k])

