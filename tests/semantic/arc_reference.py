"""Loop references for the arc-length phase of a PSM (2.2.1.2, Eq. (7)-(16)), written apart
from core.semantic: plain Python sums, no numpy cumsum or the package's binning."""

from __future__ import annotations

import math

import numpy as np


def frame_path(t, position, fps: float, start: int, end: int) -> np.ndarray:
    """The path at the frame times k / fps, start <= k < end, linearly interpolated (T, D)."""
    out = []
    for k in range(start, end):
        tk = k / fps
        j = int(np.searchsorted(t, tk, side="right")) - 1
        j = min(max(j, 0), len(t) - 2)
        w = min(max((tk - t[j]) / (t[j + 1] - t[j]), 0.0), 1.0)
        out.append([(1 - w) * position[j][d] + w * position[j + 1][d]
                    for d in range(len(position[j]))])
    return np.array(out)


def arc_bins(path, n_states: int) -> list[int]:
    """Bin of every sample under the normalised arc length of the path."""
    run, total = [0.0], 0.0
    for a, b in zip(path[:-1], path[1:], strict=True):
        total += math.sqrt(sum((float(q) - float(p)) ** 2 for p, q in zip(a, b, strict=True)))
        run.append(total)
    bins = [min(int(math.floor(s / total * n_states)), n_states - 1) for s in run]
    bins[-1] = n_states - 1
    return bins


def arc_observations(events, path, n_states: int) -> list[int]:
    """O_i = 1 when an event lies in arc-length bin i, Eq. (9)."""
    obs = [0] * n_states
    for e, b in zip(events, arc_bins(path, n_states), strict=True):
        if e:
            obs[b] = 1
    return obs


def p_event(observations: list[list[int]], eps: float) -> list[float]:
    """B[2, i] = clamp(N_i / N_ex, eps, 1 - eps), Eq. (10)-(13)."""
    n_ex = len(observations)
    return [min(max(sum(o[i] for o in observations) / n_ex, eps), 1 - eps)
            for i in range(len(observations[0]))]


def log_likelihood(p: list[float], obs: list[int]) -> float:
    """L* = sum_i log B[O_i + 1, i], Eq. (15)-(16)."""
    return sum(math.log(q if o else 1.0 - q) for q, o in zip(p, obs, strict=True))
