import itertools
import math

import numpy as np
import pytest

from core.errors import InvalidParameter
from core.semantic import (
    cross_task_likelihoods,
    expected_log_likelihood,
    expected_log_likelihood_enumerated,
    leave_one_out_log_likelihood,
    log_likelihood,
    train_psm,
)


@pytest.mark.parametrize(("m", "k", "eps"), [(8, 5, 0.01), (10, 7, 0.2), (6, 6, 0.05), (7, 1, 0.1)])
def test_closed_form_equals_enumeration(m, k, eps):
    rng = np.random.default_rng(m * 100 + k)
    pool = (rng.random((m, 9)) < rng.random(9)).astype(np.uint8)
    test = (rng.random((12, 9)) < 0.5).astype(np.uint8)
    exact = expected_log_likelihood(pool, k, test, eps)
    brute = expected_log_likelihood_enumerated(pool, k, test, eps)
    np.testing.assert_allclose(exact, brute, rtol=0, atol=1e-9)


def test_leave_one_out_equals_enumeration_over_the_others():
    rng = np.random.default_rng(8)
    obs = (rng.random((9, 6)) < 0.4).astype(np.uint8)
    loo = leave_one_out_log_likelihood(obs, 5, 0.02)
    for r in range(9):
        others = np.delete(obs, r, axis=0)
        ref = expected_log_likelihood_enumerated(others, 5, obs[r : r + 1], 0.02)
        np.testing.assert_allclose(loo[r], ref[0], rtol=0, atol=1e-9)


def _brute_force_matrix(examples, n_states, eps, fraction):
    """Train every model on every k-subset of the other raw sequences; average L*."""
    rows = [(a, n, s) for a, seqs in examples.items() for n, s in enumerate(seqs)]
    out = np.zeros((len(rows), len(examples)))
    for c, (model, seqs) in enumerate(examples.items()):
        k = round(fraction * (len(seqs) - 1))
        for r, (a, n, seq) in enumerate(rows):
            pool = [s for j, s in enumerate(seqs) if not (a == model and j == n)]
            scores = [
                log_likelihood(train_psm([pool[i] for i in subset], n_states, eps), seq)
                for subset in itertools.combinations(range(len(pool)), k)
            ]
            assert len(scores) == math.comb(len(pool), k)
            out[r, c] = np.mean(scores)
    return out


def test_cross_task_matrix_equals_brute_force_over_raw_sequences():
    rng = np.random.default_rng(5)
    profiles = {"reach": np.linspace(0.05, 0.8, 6), "pour": np.full(6, 0.6),
                "withdraw": np.linspace(0.7, 0.05, 6)}
    examples = {
        a: [(rng.random(int(rng.integers(20, 50))) < p.mean() / 4).astype(np.uint8)
            for _ in range(n)]
        for (a, p), n in zip(profiles.items(), (7, 6, 8), strict=True)
    }
    result = cross_task_likelihoods(examples, n_states=6, eps=0.03, train_fraction=0.75)
    brute = _brute_force_matrix(examples, 6, 0.03, 0.75)
    np.testing.assert_allclose(result.matrix, brute, rtol=0, atol=1e-9)
    assert result.actions == tuple(examples)
    assert result.row_actions == tuple(a for a in examples for _ in examples[a])
    assert result.train_sizes == {"reach": 4, "pour": 4, "withdraw": 5}


def test_bad_cross_validation_input_raises():
    pool = np.zeros((4, 3), dtype=np.uint8)
    with pytest.raises(InvalidParameter):
        expected_log_likelihood(pool, 5, pool)
    with pytest.raises(InvalidParameter):
        expected_log_likelihood(pool, 0, pool)
    with pytest.raises(InvalidParameter):
        cross_task_likelihoods({"a": [np.zeros(5)]}, n_states=2)
