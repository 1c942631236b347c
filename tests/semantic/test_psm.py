import json

import numpy as np
import pytest

from core.errors import InvalidData, InvalidParameter
from core.semantic import (
    PSM,
    classify,
    log_likelihood,
    observations,
    sample_events,
    train_psm,
    unknown_threshold,
)


def _seq(n_samples, event_at):
    e = np.zeros(n_samples, dtype=np.uint8)
    e[list(event_at)] = 1
    return e


# Four sequences, N_s = 3, T = 10: bins {0..2}, {3..5}, {6..9}.
HAND_SEQUENCES = [
    _seq(10, [1]),        # O = 1 0 0
    _seq(10, [1, 2, 7]),  # O = 1 0 1
    _seq(10, [9]),        # O = 0 0 1
    _seq(10, [0, 8]),     # O = 1 0 1
]


def test_training_gives_hand_computed_B():
    psm = train_psm(HAND_SEQUENCES, n_states=3, eps=0.01)
    np.testing.assert_array_equal(psm.counts, [3, 0, 3])
    # N_i / N_ex = 3/4, 0, 3/4; the middle bin is clamped up to eps.
    np.testing.assert_allclose(psm.B[1], [0.75, 0.01, 0.75])
    np.testing.assert_allclose(psm.B[0], [0.25, 0.99, 0.25])


def test_clamp_holds_and_columns_sum_to_one():
    rng = np.random.default_rng(1)
    seqs = [(rng.random(40) < rng.random()).astype(np.uint8) for _ in range(7)]
    for eps in (1e-6, 0.05, 0.3):
        psm = train_psm(seqs, n_states=8, eps=eps)
        assert np.all(psm.B >= eps) and np.all(psm.B <= 1 - eps)
        np.testing.assert_allclose(psm.B.sum(axis=0), 1.0)
    # All-event and no-event bins hit the clamp on both sides.
    psm = train_psm([np.ones(10), np.ones(10)], n_states=2, eps=0.1)
    np.testing.assert_allclose(psm.p_event, [0.9, 0.9])
    psm = train_psm([np.zeros(10)], n_states=2, eps=0.1)
    np.testing.assert_allclose(psm.p_event, [0.1, 0.1])


def test_log_likelihood_is_the_product_over_states():
    psm = train_psm(HAND_SEQUENCES, n_states=3, eps=0.01)
    seq = _seq(13, [12])  # O = 0 0 1
    o = observations(seq, 3)
    expected = 0.0
    for i in range(3):
        expected += np.log(psm.B[o[i], i])
    assert log_likelihood(psm, seq) == pytest.approx(expected, abs=1e-12)
    assert psm.log_likelihood(seq) == pytest.approx(np.log(0.25 * 0.99 * 0.75), abs=1e-12)


def _true_models():
    # 12 states, pairwise Hamming distance >= 6, P(O = 1) = 0.02 or 0.98.
    patterns = {
        "reach": [0] * 6 + [1] * 6,
        "pour": [1] * 12,
        "withdraw": [1] * 4 + [0] * 8,
    }
    return {a: PSM(np.array(p) * 48 + 1, 50, 0.01) for a, p in patterns.items()}


def test_classification_picks_the_generating_model():
    rng = np.random.default_rng(7)
    truth = _true_models()
    trained = {
        a: train_psm([sample_events(m, int(rng.integers(30, 90)), rng) for _ in range(25)], 12)
        for a, m in truth.items()
    }
    for a, m in truth.items():
        for _ in range(20):
            seq = sample_events(m, int(rng.integers(30, 200)), rng)
            result = classify(trained, seq)
            assert result.label == a
            assert set(result.log_likelihoods) == set(truth)


def test_unknown_threshold_admits_held_out_and_rejects_a_stranger():
    rng = np.random.default_rng(3)
    truth = _true_models()
    models, thresholds = {}, {}
    for a in ("reach", "withdraw"):
        train = [sample_events(truth[a], 60, rng) for _ in range(20)]
        held_out = [sample_events(truth[a], 60, rng) for _ in range(10)]
        models[a] = train_psm(train, 12)
        thresholds[a] = unknown_threshold(models[a], held_out)
        scores = [models[a].log_likelihood(s) for s in held_out]
        assert thresholds[a] == min(scores)
        for s in held_out:
            assert classify({a: models[a]}, s, {a: thresholds[a]}).label == a
    stranger = np.zeros(60, dtype=np.uint8)
    stranger[::3] = 1  # events in every bin: the "pour" pattern
    assert classify(models, stranger, thresholds).label is None


def test_sampled_observations_follow_B():
    rng = np.random.default_rng(11)
    psm = PSM(np.array([0, 2, 5, 8, 10]), 10, 0.05)
    obs = np.stack([observations(sample_events(psm, 23, rng), 5) for _ in range(4000)])
    # Each bin is Bernoulli(p); 5 standard errors.
    se = np.sqrt(psm.p_event * (1 - psm.p_event) / obs.shape[0])
    assert np.all(np.abs(obs.mean(axis=0) - psm.p_event) < 5 * se)


def test_json_round_trip_is_exact():
    psm = train_psm(HAND_SEQUENCES, n_states=3, eps=0.037)
    back = PSM.from_dict(json.loads(json.dumps(psm.to_dict())))
    np.testing.assert_array_equal(back.counts, psm.counts)
    assert back.n_examples == psm.n_examples and back.eps == psm.eps
    np.testing.assert_array_equal(back.B, psm.B)


def test_from_dict_rejects_bad_dicts():
    good = train_psm(HAND_SEQUENCES, n_states=3).to_dict()
    with pytest.raises(InvalidData):
        PSM.from_dict({**good, "extra": 1})
    with pytest.raises(InvalidData):
        PSM.from_dict({**good, "schema": "psm/0"})
    with pytest.raises(InvalidData):
        PSM.from_dict({**good, "counts": [1, 2]})
    with pytest.raises(InvalidData):
        PSM.from_dict({**good, "counts": [1, 2, 9]})  # above n_examples


@pytest.mark.parametrize("eps", [0.0, 0.5, -0.1, 0.7, float("nan")])
def test_eps_outside_open_interval_raises(eps):
    with pytest.raises(InvalidParameter):
        train_psm(HAND_SEQUENCES, n_states=3, eps=eps)


def test_bad_training_input_raises():
    with pytest.raises(InvalidData):
        train_psm([], n_states=3)
    with pytest.raises(InvalidParameter):
        train_psm(HAND_SEQUENCES, n_states=0)
    with pytest.raises(InvalidData):
        train_psm([np.array([0, 1, 0])], n_states=4)  # shorter than N_s
    with pytest.raises(InvalidData):
        train_psm([np.array([0, 1, 3, 0])], n_states=2)
    with pytest.raises(InvalidData):
        log_likelihood(train_psm(HAND_SEQUENCES, 3), np.array([1, 0]))
    with pytest.raises(InvalidParameter):
        classify({}, HAND_SEQUENCES[0])
