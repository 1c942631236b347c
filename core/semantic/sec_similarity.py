"""Similarity of two semantic event chains and the nearest-class SEC classifier (2.1.1).

After Aksoy et al. (2011) with two choices of ours (stated here once):

- spatial: each row is compressed to the string of its distinct successive values; two rows
  are compared by sub-string search (slide the shorter string along the longer, count equal
  entries, divide by the longer length, keep the best shift). Aksoy et al. match each row of one
  chain to its best row of the other; we take the best one-to-one row assignment (Hungarian
  method) and divide its total by the larger row count, so the measure is symmetric and rows
  without a partner count as 0. Ties between equally good assignments go to the one whose
  uncompressed rows agree best.
- temporal: with the rows put in correspondence, each chain's derivative (the transition
  ``before -> after`` of every row between successive columns) is compared column by column
  (share of matched rows with the same transition); the longest similar subsequence (the
  monotone column alignment with the largest total similarity) divided by the larger column
  count is the temporal similarity.

Both lie in [0, 1], are 1 for a chain and itself or a row-permuted copy of it.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linear_sum_assignment

from core.errors import InvalidData
from core.semantic.sec import SemanticEventChain

__all__ = ["SECClassifier", "SECSimilarity", "row_similarity", "sec_similarity"]

_TIE_BREAK = 1e-6


def row_similarity(a: ArrayLike, b: ArrayLike) -> float:
    """Sub-string similarity of two code strings (Aksoy et al. 2011), in [0, 1].

    The shorter string slides along the longer; the best count of equal entries is divided by
    the longer length. Two empty strings have similarity 1.
    """
    x, y = np.asarray(a), np.asarray(b)
    if x.shape[0] > y.shape[0]:
        x, y = y, x
    if y.shape[0] == 0:
        return 1.0
    shifts = y.shape[0] - x.shape[0] + 1
    best = max(int(np.sum(x == y[s : s + x.shape[0]])) for s in range(shifts))
    return best / y.shape[0]


@dataclass(frozen=True)
class SECSimilarity:
    """Similarity of two chains.

    Attributes:
        spatial: row-based similarity in [0, 1].
        temporal: column-based similarity in [0, 1].
        row_pairs: (K, 2) matched row indices (row of a, row of b).
    """

    spatial: float
    temporal: float
    row_pairs: NDArray[np.int64]

    @property
    def total(self) -> float:
        """The mean of spatial and temporal similarity."""
        return 0.5 * (self.spatial + self.temporal)


def _similarity_matrix(rows_a: Sequence[NDArray], rows_b: Sequence[NDArray]) -> NDArray:
    return np.array([[row_similarity(x, y) for y in rows_b] for x in rows_a]).reshape(
        len(rows_a), len(rows_b)
    )


def _longest_similar_subsequence(sim: NDArray) -> float:
    """Largest total similarity of a monotone one-to-one alignment of columns."""
    m, n = sim.shape
    d = np.zeros((m + 1, n + 1))
    for i in range(1, m + 1):
        for j in range(1, n + 1):
            d[i, j] = max(d[i - 1, j], d[i, j - 1], d[i - 1, j - 1] + sim[i - 1, j - 1])
    return float(d[m, n])


def _temporal(a: SemanticEventChain, b: SemanticEventChain, rp: NDArray) -> float:
    da, db = a.derivative()[rp[:, 0]], b.derivative()[rp[:, 1]]
    if da.shape[1] == 0 or db.shape[1] == 0:
        return 1.0 if da.shape[1] == db.shape[1] else 0.0
    sim = _similarity_matrix(list(da.T), list(db.T))
    return _longest_similar_subsequence(sim) / max(da.shape[1], db.shape[1])


def sec_similarity(a: SemanticEventChain, b: SemanticEventChain) -> SECSimilarity:
    """Spatial and temporal similarity of two chains (module docstring; Aksoy et al. 2011).

    Raises:
        InvalidData: if either chain has no rows.
    """
    if a.n_rows == 0 or b.n_rows == 0:
        raise InvalidData(f"chains need rows to compare, got {a.n_rows} and {b.n_rows}")
    spatial = _similarity_matrix(a.compressed_rows(), b.compressed_rows())
    full = _similarity_matrix(list(a.table), list(b.table))
    ia, ib = linear_sum_assignment(-(spatial + _TIE_BREAK * full))
    rp = np.column_stack([ia, ib]).astype(np.int64)
    s = float(spatial[ia, ib].sum()) / max(a.n_rows, b.n_rows)
    return SECSimilarity(s, _temporal(a, b, rp), rp)


@dataclass(frozen=True)
class SECClassifier:
    """Nearest-class SEC classifier, the baseline the PSM is compared against (2.1.1).

    A chain gets the action whose training chains have the highest mean total similarity.

    Attributes:
        examples: per action, its training chains (at least one each).
    """

    examples: Mapping[str, Sequence[SemanticEventChain]]

    def __post_init__(self) -> None:
        """Check that there is at least one action and each has a chain."""
        if len(self.examples) == 0:
            raise InvalidData("SECClassifier needs at least one action")
        empty = [a for a, c in self.examples.items() if len(c) == 0]
        if empty:
            raise InvalidData(f"actions without training chains: {empty}")

    def scores(self, chain: SemanticEventChain) -> dict[str, float]:
        """Mean total similarity of ``chain`` to each action's training chains."""
        return {
            a: float(np.mean([sec_similarity(chain, c).total for c in cs]))
            for a, cs in self.examples.items()
        }

    def classify(self, chain: SemanticEventChain) -> str:
        """The best-scoring action's name (ties to the first action in ``examples``)."""
        s = self.scores(chain)
        return max(s, key=s.__getitem__)
