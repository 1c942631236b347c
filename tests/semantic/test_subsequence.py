import numpy as np
import pytest

from core.errors import InvalidData, InvalidParameter
from core.semantic import (
    PSM,
    score_subsequences,
    score_subsequences_naive,
    uniform_state_index,
    window_bin_bounds,
)


def _random_psm(rng, n_states):
    return PSM(rng.integers(0, 11, n_states), 10, 0.02)


@pytest.mark.parametrize(("n_samples", "n_states", "lo", "hi"),
                         [(90, 5, 5, 40), (60, 1, 2, 60), (50, 7, 9, 200), (40, 4, 40, 40)])
def test_vectorised_scores_equal_the_naive_loop(n_samples, n_states, lo, hi):
    rng = np.random.default_rng(n_samples + n_states)
    psm = _random_psm(rng, n_states)
    events = (rng.random(n_samples) < 0.15).astype(np.uint8)
    fast = score_subsequences(psm, events, lo, hi)
    slow = score_subsequences_naive(psm, events, lo, hi)
    np.testing.assert_array_equal(fast.starts, slow.starts)
    np.testing.assert_array_equal(fast.ends, slow.ends)
    np.testing.assert_allclose(fast.scores, slow.scores, rtol=0, atol=1e-12)
    lengths = np.arange(lo, min(hi, n_samples) + 1)
    assert len(fast) == int(np.sum(n_samples - lengths + 1))


@pytest.mark.parametrize("n_states", [1, 3, 8, 13])
def test_bin_bounds_agree_with_per_sample_bins(n_states):
    for length in range(max(2, n_states), 80):
        b = window_bin_bounds(length, n_states)
        per_sample = np.repeat(np.arange(n_states), np.diff(b))
        np.testing.assert_array_equal(per_sample, uniform_state_index(length, n_states))


def test_top_k_is_the_sorted_prefix_of_all_windows():
    rng = np.random.default_rng(2)
    psm = _random_psm(rng, 4)
    events = (rng.random(70) < 0.2).astype(np.uint8)
    scores = score_subsequences(psm, events, 6, 30)
    ranked = sorted(scores.as_tuples(), key=lambda w: (-w[2], w[0], w[1]))
    top = scores.top(25).as_tuples()
    assert top == ranked[:25]
    assert len(scores.top(10 ** 6)) == len(scores)


def test_window_lengths_and_sequence_length_are_checked():
    psm = PSM(np.array([1, 2, 3, 4, 5]), 5)
    events = np.zeros(30, dtype=np.uint8)
    with pytest.raises(InvalidParameter):
        score_subsequences(psm, events, 4, 20)  # shorter than N_s = 5: rejected
    with pytest.raises(InvalidParameter):
        score_subsequences(psm, events, 10, 9)
    with pytest.raises(InvalidData):
        score_subsequences(psm, events[:8], 10, 20)
    with pytest.raises(InvalidData):
        score_subsequences(psm, np.full(30, 2), 10, 20)
    with pytest.raises(InvalidParameter):
        score_subsequences(psm, events, 10, 20).top(0)
