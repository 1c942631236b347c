"""Semantic event chains (SEC), thesis 2.1.1, after Aksoy et al. (2011): the symbolic baseline.

Notation:

- ``relations``: (T, P) relation codes per frame and segment pair: 1 touching, 2 not touching,
  9 absent (either segment missing), as in DESIGN.md's ``events.npz``.
- ``pairs``: (P, 2) the segment ids of each row.
- a chain's ``table``: (P, C) the relations at the C frames where some relation changes (the
  first frame is always a column); ``frames``: (C,) those frame indices.

De-noising (2.1.1.1) works on relation tables, where durations are in frames: flicker shorter
than ``min_frames`` is merged into its neighbour, one hand touches at most one object, and rows
that never change are dropped.

The similarity of two chains and the nearest-class SEC classifier are in
:mod:`core.semantic.sec_similarity`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter, ShapeMismatch

__all__ = [
    "ABSENT",
    "NOT_TOUCHING",
    "RELATION_CODES",
    "TOUCHING",
    "SemanticEventChain",
    "check_codes",
    "check_relations",
    "denoise_relations",
    "drop_static_rows",
    "enforce_single_contact",
    "event_chain",
    "events_from_relations",
    "remove_flicker",
]

TOUCHING = 1
NOT_TOUCHING = 2
ABSENT = 9
RELATION_CODES = (TOUCHING, NOT_TOUCHING, ABSENT)


def check_codes(relations: ArrayLike) -> NDArray[np.int8]:
    """Validate a relation table: (T, P), T >= 1, codes in {1, 2, 9}; returned as int8.

    Raises:
        ShapeMismatch: on a wrong shape; InvalidData: on a code other than 1, 2, 9.
    """
    r = np.asarray(relations)
    if r.ndim != 2 or r.shape[0] < 1:
        raise ShapeMismatch(f"relations must have shape (T, P) with T >= 1, got {r.shape}")
    bad = ~np.isin(r, RELATION_CODES)
    if np.any(bad):
        t, j = (int(v[0]) for v in np.nonzero(bad))
        raise InvalidData(
            f"relation code {r[t, j]!r} at frame {t}, pair {j} is not one of {RELATION_CODES} "
            "(1 touching, 2 not touching, 9 absent)"
        )
    return r.astype(np.int8)


def check_relations(relations: ArrayLike, pairs: ArrayLike) -> tuple[NDArray, NDArray]:
    """Validate a relation table and its pairs.

    Args:
        relations: (T, P) codes in {1, 2, 9}, T >= 1.
        pairs: (P, 2) integer segment ids.

    Returns:
        (relations as int8, pairs as int64).

    Raises:
        ShapeMismatch: on wrong shapes; InvalidData: on a code other than 1, 2, 9.
    """
    r = check_codes(relations)
    p = np.asarray(pairs)
    if p.shape != (r.shape[1], 2):
        raise ShapeMismatch(f"pairs must have shape ({r.shape[1]}, 2), got {p.shape}")
    if p.dtype.kind not in "iu":
        raise InvalidData(f"pairs must be integer segment ids, got dtype {p.dtype}")
    return r, p.astype(np.int64)


def events_from_relations(relations: ArrayLike) -> NDArray[np.uint8]:
    """E(t) = 1 at the frames where any relation changes from the previous frame, Eq. (1).

    Args:
        relations: (T, P) codes in {1, 2, 9}.

    Returns:
        (T,) uint8; frame 0 is 0.
    """
    r = check_codes(relations)
    change = np.any(r[1:] != r[:-1], axis=1)
    return np.concatenate([[0], change]).astype(np.uint8)


@dataclass(frozen=True)
class SemanticEventChain:
    """A semantic event chain: relations at the frames where they change (2.1.1, Fig. 2g).

    Attributes:
        table: (P, C) int8 relation codes, one column per semantic event (first frame included).
        frames: (C,) frame index of each column.
        pairs: (P, 2) segment ids of each row.
    """

    table: NDArray[np.int8]
    frames: NDArray[np.int64]
    pairs: NDArray[np.int64]

    @property
    def n_rows(self) -> int:
        """P, the number of segment pairs."""
        return int(self.table.shape[0])

    @property
    def n_columns(self) -> int:
        """C, the number of columns."""
        return int(self.table.shape[1])

    def compressed_rows(self) -> list[NDArray[np.int8]]:
        """Each row with successive repeats merged (the strings of the spatial analysis)."""
        return [_compress_row(row) for row in self.table]

    def derivative(self) -> NDArray[np.int16]:
        """(P, C - 1) transitions before -> after between successive columns, coded 10 a + b."""
        t = self.table.astype(np.int16)
        return t[:, :-1] * 10 + t[:, 1:]


def _compress_row(row: NDArray) -> NDArray:
    keep = np.concatenate([[True], row[1:] != row[:-1]])
    return row[keep]


def event_chain(relations: ArrayLike, pairs: ArrayLike) -> SemanticEventChain:
    """Build the SEC of a relation table: keep the first frame and every frame with a change.

    Args:
        relations: (T, P) codes in {1, 2, 9}.
        pairs: (P, 2) segment ids.
    """
    r, p = check_relations(relations, pairs)
    cols = np.flatnonzero(np.concatenate([[True], np.any(r[1:] != r[:-1], axis=1)]))
    return SemanticEventChain(np.ascontiguousarray(r[cols].T), cols.astype(np.int64), p)


def _runs(row: NDArray) -> list[tuple[int, int]]:
    """(start, stop) of every run of equal values in a 1-D array."""
    edges = np.flatnonzero(row[1:] != row[:-1]) + 1
    bounds = np.concatenate([[0], edges, [row.shape[0]]])
    return [(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def _flicker_priority(runs: list[tuple[int, int]], values: list[int], n: int) -> tuple:
    """Sort key of a short run: shortest first, blips (A B A) first, best-supported first."""
    a, b = runs[n]
    sandwiched = 0 < n < len(runs) - 1 and values[n - 1] == values[n + 1]
    support = sum(runs[m][1] - runs[m][0] for m in (n - 1, n + 1) if 0 <= m < len(runs))
    return (b - a, not sandwiched, -support, a)


def _merge_value(runs: list[tuple[int, int]], values: list[int], n: int) -> int:
    """The value a short run takes: the longer neighbour's (the earlier one on a tie)."""
    neighbours = [m for m in (n - 1, n + 1) if 0 <= m < len(runs)]
    m = max(neighbours, key=lambda m: (runs[m][1] - runs[m][0], -m))
    return values[m]


def _remove_row_flicker(row: NDArray, min_frames: int) -> NDArray:
    out = row.copy()
    while True:
        runs = _runs(out)
        values = [int(out[a]) for a, _ in runs]
        short = [n for n, (a, b) in enumerate(runs) if b - a < min_frames]
        if len(runs) == 1 or not short:
            return out
        n = min(short, key=lambda n: _flicker_priority(runs, values, n))
        a, b = runs[n]
        out[a:b] = _merge_value(runs, values, n)


def remove_flicker(relations: ArrayLike, pairs: ArrayLike, min_frames: int) -> NDArray[np.int8]:
    """Merge every run of a relation shorter than ``min_frames`` into its neighbours (2.1.1.1).

    Repeatedly, one short run is merged: the shortest; among equals a blip (A B A) before a
    step (A B C), then the one with the longest neighbours, then the earliest. It takes the
    value of its longer neighbour (for a blip, the value on both sides). A row that is one
    single run is left as it is.

    Args:
        relations: (T, P) codes in {1, 2, 9}.
        pairs: (P, 2) segment ids.
        min_frames: shortest run kept [frames], >= 1 (1 changes nothing).

    Returns:
        (T, P) de-flickered codes.
    """
    r, _ = check_relations(relations, pairs)
    if isinstance(min_frames, bool) or not isinstance(min_frames, int) or min_frames < 1:
        raise InvalidParameter(f"min_frames must be an integer >= 1, got {min_frames!r}")
    return np.stack([_remove_row_flicker(r[:, j], min_frames) for j in range(r.shape[1])], 1)


def enforce_single_contact(
    relations: ArrayLike, pairs: ArrayLike, hand: int
) -> NDArray[np.int8]:
    """One hand touches at most one object at a time (2.1.1.1).

    Where the hand touches several segments in a frame, the contact that began earliest (and
    has lasted without a break) is kept, ties to the lower row; the others become 2.

    Args:
        relations: (T, P) codes in {1, 2, 9}.
        pairs: (P, 2) segment ids.
        hand: the hand's segment id; it must occur in ``pairs``.

    Raises:
        InvalidParameter: if ``hand`` is in no pair.
    """
    r, p = check_relations(relations, pairs)
    rows = np.flatnonzero(np.any(p == hand, axis=1))
    if rows.size == 0:
        raise InvalidParameter(
            f"hand segment {hand!r} is in no pair; segments present: {sorted(set(p.ravel()))}"
        )
    out = r.copy()
    onset = np.full(rows.size, -1)
    for t in range(r.shape[0]):
        touching = r[t, rows] == TOUCHING
        onset = np.where(touching, np.where(onset < 0, t, onset), -1)
        if touching.sum() > 1:
            keep = np.flatnonzero(touching)[np.argmin(onset[touching])]
            drop = rows[touching & (np.arange(rows.size) != keep)]
            out[t, drop] = NOT_TOUCHING
    return out


def drop_static_rows(relations: ArrayLike, pairs: ArrayLike) -> tuple[NDArray, NDArray]:
    """Drop the rows whose relation never changes (2.1.1.1).

    Returns:
        (relations (T, P'), pairs (P', 2)) with only the rows that change.
    """
    r, p = check_relations(relations, pairs)
    keep = np.any(r != r[:1], axis=0)
    return r[:, keep], p[keep]


def denoise_relations(
    relations: ArrayLike, pairs: ArrayLike, min_frames: int, hand: int | None = None
) -> tuple[NDArray, NDArray]:
    """SEC de-noising (2.1.1.1): flicker, then the single-contact rule, then static rows.

    Args:
        relations: (T, P) codes in {1, 2, 9}.
        pairs: (P, 2) segment ids.
        min_frames: shortest relation run kept [frames].
        hand: the hand's segment id, or None to skip the single-contact rule.

    Returns:
        (relations (T, P'), pairs (P', 2)).
    """
    r = remove_flicker(relations, pairs, min_frames)
    if hand is not None:
        r = enforce_single_contact(r, pairs, hand)
    return drop_static_rows(r, pairs)
