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
from core.semantic.subsequence import (
    MAX_CODE_STATES,
    TIE,
    SubsequenceScores,
    score_subsequences_by_length,
    window_codes,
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


@pytest.mark.parametrize(("n_samples", "n_states", "lo", "hi", "rate"),
                         [(300, 10, 47, 117, 0.3), (120, 13, 13, 60, 0.1), (80, 2, 2, 80, 0.5),
                          (200, 6, 6, 25, 0.02)])
def test_codes_give_the_per_window_scores(n_samples, n_states, lo, hi, rate):
    """The bit-code path equals Eq. (15) on each sliced window (to 1e-9) and the per-length
    gathers, window for window; (120, 13) has more codes (2^13) than windows (the unique path)."""
    rng = np.random.default_rng(n_samples * n_states)
    psm = _random_psm(rng, n_states)
    events = (rng.random(n_samples) < rate).astype(np.uint8)
    fast = score_subsequences(psm, events, lo, hi)
    for ref in (score_subsequences_naive(psm, events, lo, hi),
                score_subsequences_by_length(psm, events, lo, hi)):
        np.testing.assert_array_equal(fast.starts, ref.starts)
        np.testing.assert_array_equal(fast.ends, ref.ends)
        np.testing.assert_allclose(fast.scores, ref.scores, rtol=0, atol=1e-9)


def test_window_codes_are_the_observation_bits():
    rng = np.random.default_rng(5)
    events = (rng.random(90) < 0.2).astype(np.uint8)
    lengths = np.arange(7, 40)
    codes = window_codes(events, lengths, 7)
    for row, length in enumerate(lengths):
        for s in range(0, 90 - length + 1, 7):
            b = window_bin_bounds(int(length), 7)
            obs = [int(events[s + b[i] : s + b[i + 1]].any()) for i in range(7)]
            assert codes[row, s] == sum(o << i for i, o in enumerate(obs))


def test_equal_observations_are_exact_ties_and_rank_orders_like_lexsort():
    """Windows with the same O (or the same weights in another order: equal p_i) share one
    score bit for bit and one rank; order() is the (-score, start, end) sort."""
    rng = np.random.default_rng(6)
    psm = PSM(np.array([9, 3, 3, 9, 3, 1, 3, 9]), 10, 0.02)  # repeated p_i
    events = (rng.random(150) < 0.25).astype(np.uint8)
    fast = score_subsequences(psm, events, 8, 60)
    ref = score_subsequences_naive(psm, events, 8, 60)
    groups = np.round(ref.scores / TIE / 1e3).astype(np.int64)  # far coarser than round-off
    for g in np.unique(groups):
        same = fast.scores[groups == g]
        assert np.all(same == same[0])
        assert np.unique(fast.rank[groups == g]).size == 1
    np.testing.assert_array_equal(fast.order(), np.lexsort((fast.ends, fast.starts, -fast.scores)))
    rankless = SubsequenceScores(fast.starts, fast.ends, fast.scores)
    np.testing.assert_array_equal(rankless.order(), fast.order())
    assert np.all(np.diff(fast.scores[fast.order()]) <= 0)


def test_many_states_take_the_per_length_path():
    rng = np.random.default_rng(7)
    n = MAX_CODE_STATES + 1
    psm = _random_psm(rng, n)
    events = (rng.random(150) < 0.3).astype(np.uint8)
    fast = score_subsequences(psm, events, n, n + 20)
    slow = score_subsequences_naive(psm, events, n, n + 20)
    np.testing.assert_allclose(fast.scores, slow.scores, rtol=0, atol=1e-9)
    assert fast.rank is None
