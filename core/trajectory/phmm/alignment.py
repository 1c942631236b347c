"""Hard alignments of training sequences to states: where Baum-Welch starts (``START_KINDS``).

EM finds a local maximum, and which one depends on the start. A start is a hard alignment
gamma_n (T_n, S) of every sequence; the M-step on it gives the first model.

- ``"equal"``: each sequence split into S equal consecutive parts, one per state. Right when
  every sequence runs through every state at a similar pace; wrong when some sequences stop
  early (they are stretched over all S states).
- ``"segments"``: each sequence cut into k_n <= S consecutive pieces by the best piecewise
  constant fit (least squares, dynamic programming over all cut points), k_n chosen by BIC, the
  pieces assigned to states 0 .. k_n - 1. Theta is fixed within a sequence, so the state means
  are constant within it; a sequence that stops early gets fewer pieces.
- random alignments (:func:`random_alignment`): one duration profile drawn for all sequences
  (Dirichlet shares of a random total length), each sequence's clock stretched at random by up
  to 15 %, states in order.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidParameter
from core.trajectory.phmm.model import uniform_alignment

__all__ = ["MAX_SEGMENT_POINTS", "START_KINDS", "alignment", "random_alignment",
           "segment_alignment", "best_segmentations"]

START_KINDS = ("equal", "segments")
MAX_SEGMENT_POINTS = 256
"""Longer sequences are averaged in equal runs down to this many points before cutting."""


def alignment(kind: str, xs: Sequence[NDArray[np.float64]], n_states: int) -> list[NDArray]:
    """The hard alignment of ``kind`` (one of :data:`START_KINDS`) of every sequence.

    Raises:
        InvalidParameter: an unknown kind.
    """
    if kind == "equal":
        return [uniform_alignment(x.shape[0], n_states) for x in xs]
    if kind == "segments":
        return segment_alignment(xs, n_states)
    raise InvalidParameter(f"start {kind!r} is unknown; allowed: {START_KINDS}")


def _hard(bounds: Sequence[int], length: int, n_states: int) -> NDArray[np.float64]:
    """The hard alignment gamma (T, S) with samples bounds[i] .. bounds[i + 1] - 1 in state i."""
    gamma = np.zeros((length, n_states))
    for i in range(len(bounds) - 1):
        gamma[bounds[i]:bounds[i + 1], i] = 1.0
    return gamma


def best_segmentations(x: NDArray[np.float64], k_max: int) -> list[tuple[float, list[int]]]:
    """The least-squares piecewise constant fits of x (T, D) with k = 1 .. k_max pieces.

    Returns:
        For each k, (residual sum of squares [x unit^2], cut points 0 = c_0 < ... < c_k = T).
    """
    n = x.shape[0]
    c1 = np.concatenate([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    c2 = np.concatenate([[0.0], np.cumsum(np.einsum("td,td->t", x, x))])
    a, b = np.arange(n + 1)[:, None], np.arange(n + 1)[None]
    s1 = c1[None] - c1[:, None]
    cost = (c2[None] - c2[:, None]) - np.einsum("abd,abd->ab", s1, s1) / np.maximum(b - a, 1)
    cost[b <= a] = np.inf
    best = np.full((k_max + 1, n + 1), np.inf)
    best[0, 0] = 0.0
    arg = np.zeros((k_max + 1, n + 1), dtype=np.int64)
    for k in range(1, k_max + 1):
        total = best[k - 1][:, None] + cost
        arg[k] = np.argmin(total, axis=0)
        best[k] = total[arg[k], np.arange(n + 1)]
    out = []
    for k in range(1, k_max + 1):
        cuts, end = [n], n
        for j in range(k, 0, -1):
            end = int(arg[j, end])
            cuts.append(end)
        out.append((float(best[k, n]), cuts[::-1]))
    return out


def _pooled(x: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """The sequence averaged over equal runs (at most MAX_SEGMENT_POINTS), and the runs' edges."""
    edges = np.linspace(0, x.shape[0], min(x.shape[0], MAX_SEGMENT_POINTS) + 1).astype(np.int64)
    sums = np.add.reduceat(x, edges[:-1], axis=0)
    return sums / np.diff(edges)[:, None], edges


def segment_alignment(xs: Sequence[NDArray[np.float64]], n_states: int) -> list[NDArray]:
    """The ``"segments"`` start (module docstring): k_n pieces by BIC, states 0 .. k_n - 1.

    BIC of k pieces: (T D / 2) log(RSS_k / (T D)) + k (D + 1) / 2 log T.
    """
    out = []
    for x in xs:
        pooled, edges = _pooled(x)
        n, d = pooled.shape
        fits = best_segmentations(pooled, min(n_states, n))
        bic = [n * d / 2 * np.log(max(rss, 1e-300) / (n * d)) + k * (d + 1) / 2 * np.log(n)
               for k, (rss, _) in enumerate(fits, start=1)]
        cuts = fits[int(np.argmin(bic))][1]
        out.append(_hard([int(edges[c]) for c in cuts], x.shape[0], n_states))
    return out


def random_alignment(
    lengths: Sequence[int], n_states: int, rng: np.random.Generator
) -> list[NDArray[np.float64]]:
    """A random start (module docstring): one duration profile, each clock stretched."""
    total = rng.uniform(0.6, 1.6) * float(np.median(lengths))
    edges = np.cumsum(rng.dirichlet(np.full(n_states, 2.0)) * total)
    out = []
    for length in lengths:
        stretch = rng.uniform(0.85, 1.15)
        state = np.minimum(np.searchsorted(edges * stretch, np.arange(length), side="right"),
                           n_states - 1)
        gamma = np.zeros((length, n_states))
        gamma[np.arange(length), state] = 1.0
        out.append(gamma)
    return out
