import json

import numpy as np
import pytest
from scipy.integrate import quad

from core.errors import InvalidData, InvalidParameter
from core.semantic import KDEPSM, PSM, classify, event_phases, sample_events, train_kde_psm


def test_intensity_integrates_to_expected_count():
    model = KDEPSM(np.array([0.0, 0.02, 0.5, 0.97, 1.0]), 3, bandwidth=0.08, floor=0.2)
    integral, _ = quad(lambda x: float(model.intensity(np.array([x]))[0]), 0, 1,
                       points=[0.02, 0.5, 0.97], epsabs=1e-12)
    assert model.expected_count() == pytest.approx(integral, abs=1e-9)
    # Reflection keeps all kernel mass inside [0, 1] for narrow kernels: 5 events over 3 examples.
    assert model.expected_count() == pytest.approx(5 / 3 + 0.2, abs=1e-6)


def test_log_likelihood_by_hand():
    h, floor = 0.1, 0.05
    model = KDEPSM(np.array([0.5]), 1, bandwidth=h, floor=floor)
    events = np.zeros(11, dtype=np.uint8)
    events[[5, 10]] = 1  # phases 0.5 and 1.0
    def gauss(x, c):
        return np.exp(-0.5 * ((x - c) / h) ** 2) / (h * np.sqrt(2 * np.pi))
    lam = [gauss(x, 0.5) + gauss(x, -0.5) + gauss(x, 1.5) + floor for x in (0.5, 1.0)]
    assert model.log_likelihood(events) == pytest.approx(
        np.log(lam[0]) + np.log(lam[1]) - model.expected_count(), abs=1e-12
    )
    np.testing.assert_allclose(event_phases(events), [0.5, 1.0])


def test_kde_classification_picks_the_generating_model():
    rng = np.random.default_rng(4)
    truth = {
        "reach": PSM(np.array([0] * 6 + [1] * 6) * 48 + 1, 50),
        "pour": PSM(np.ones(12, dtype=int) * 49, 50),
        "withdraw": PSM(np.array([1] * 4 + [0] * 8) * 48 + 1, 50),
    }
    models = {
        a: train_kde_psm([sample_events(m, int(rng.integers(40, 120)), rng) for _ in range(25)],
                         bandwidth=0.04)
        for a, m in truth.items()
    }
    for a, m in truth.items():
        for _ in range(15):
            assert classify(models, sample_events(m, int(rng.integers(40, 200)), rng)).label == a


def test_json_round_trip_is_exact():
    rng = np.random.default_rng(0)
    model = train_kde_psm([(rng.random(50) < 0.1).astype(np.uint8) for _ in range(4)], 0.05, 0.3)
    back = KDEPSM.from_dict(json.loads(json.dumps(model.to_dict())))
    np.testing.assert_array_equal(back.centres, model.centres)
    seq = (rng.random(70) < 0.1).astype(np.uint8)
    assert back.log_likelihood(seq) == model.log_likelihood(seq)
    with pytest.raises(InvalidData):
        KDEPSM.from_dict({**model.to_dict(), "bins": 3})


def test_bad_input_raises():
    with pytest.raises(InvalidData):
        train_kde_psm([], bandwidth=0.1)
    for h in (0.0, -1.0, 2.0, float("inf")):
        with pytest.raises(InvalidParameter):
            train_kde_psm([np.array([0, 1, 0])], bandwidth=h)
    with pytest.raises(InvalidParameter):
        train_kde_psm([np.array([0, 1, 0])], bandwidth=0.1, floor=0.0)
    with pytest.raises(InvalidData):
        train_kde_psm([np.array([0, 5, 0])], bandwidth=0.1)
