"""top_subsequences: the k best windows of score_subsequences, in memory bounded apart from T."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from core.errors import InvalidParameter
from core.semantic import PSM, score_subsequences, top_subsequences, window_count
from core.semantic.subsequence import score_subsequences_by_length


def _case(rng: np.random.Generator, n_states: int, t: int, p: float = 0.1):
    psm = PSM(rng.integers(0, 6, n_states), 5)
    return psm, (rng.random(t) < p).astype(np.uint8)


@pytest.mark.parametrize(("n_states", "t", "lo", "hi", "k", "chunk"), [
    (10, 300, 10, 120, 5, 1 << 22),   # one chunk
    (10, 300, 10, 300, 30, 4000),     # one length a chunk
    (4, 200, 4, 200, 7, 900),         # a few lengths a chunk, many ties
    (1, 50, 2, 50, 3, 100),
    (20, 400, 20, 150, 10, 20_000),
])
def test_the_top_windows_equal_the_full_scoring(n_states, t, lo, hi, k, chunk) -> None:
    rng = np.random.default_rng(n_states * 1000 + t)
    for _ in range(3):
        psm, events = _case(rng, n_states, t)
        want = score_subsequences(psm, events, lo, hi).top(k)
        got = top_subsequences(psm, events, lo, hi, k, chunk_elements=chunk)
        np.testing.assert_array_equal(got.starts, want.starts)
        np.testing.assert_array_equal(got.ends, want.ends)
        np.testing.assert_array_equal(got.scores, want.scores)


def test_past_62_states_the_top_windows_equal_the_per_length_scoring() -> None:
    psm, events = _case(np.random.default_rng(70), 70, 160)
    want = score_subsequences_by_length(psm, events, 70, 160).top(6)
    got = top_subsequences(psm, events, 70, 160, 6)
    np.testing.assert_array_equal(np.c_[got.starts, got.ends], np.c_[want.starts, want.ends])
    np.testing.assert_array_equal(got.scores, want.scores)


def test_memory_does_not_grow_with_the_recording() -> None:
    psm, events = _case(np.random.default_rng(1), 10, 60_000, 0.05)
    tracemalloc.start()
    try:
        top = top_subsequences(psm, events, 10, 400, 5, chunk_elements=1 << 20)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert len(top) == 5
    # all 2.3e7 windows at once would take gigabytes; one chunk of 2^20 cells is some 40 MB
    assert window_count(60_000, 10, 400) > 2e7
    assert peak < 64 * 2**20, f"{peak / 2**20:.0f} MB"


def test_window_count_counts_every_window() -> None:
    for t, lo, hi in [(10, 2, 10), (10, 3, 4), (100, 10, 1000), (5, 6, 9), (7, 7, 7)]:
        brute = sum(t - length + 1 for length in range(lo, min(hi, t) + 1))
        assert window_count(t, lo, hi) == brute


def test_k_must_be_positive() -> None:
    psm, events = _case(np.random.default_rng(2), 5, 50)
    with pytest.raises(InvalidParameter, match="k must be an integer >= 1"):
        top_subsequences(psm, events, 5, 20, 0)
