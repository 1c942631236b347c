from fractions import Fraction

import numpy as np
import pytest

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.semantic import (
    EventSequence,
    arc_length_phase,
    observations,
    state_index,
    uniform_phase,
    uniform_state_index,
)


@pytest.mark.parametrize(
    ("n_samples", "n_states"),
    [(t, n) for t in (2, 3, 7, 10, 31, 100) for n in (1, 2, 3, 7, 10) if t >= n],
)
def test_uniform_bins_match_exact_rational_phase(n_samples, n_states):
    expected = [
        min(int(Fraction(k, n_samples - 1) * n_states), n_states - 1) for k in range(n_samples)
    ]
    got = uniform_state_index(n_samples, n_states)
    np.testing.assert_array_equal(got, expected)
    # Every bin holds at least one sample once T >= N_s.
    assert set(got.tolist()) == set(range(n_states))


def test_float_phase_binning_agrees_with_integer_binning_off_edges():
    phi = uniform_phase(101)
    idx = state_index(phi, 7)
    np.testing.assert_array_equal(idx, uniform_state_index(101, 7))


def test_observations_by_hand():
    # T = 10, N_s = 3: phi_k = k / 9, bins {0,1,2}, {3,4,5}, {6,7,8,9}.
    events = np.zeros(10, dtype=int)
    events[[1, 9]] = 1
    np.testing.assert_array_equal(observations(events, 3), [1, 0, 1])
    events = np.zeros(10, dtype=int)
    events[[3, 5]] = 1
    np.testing.assert_array_equal(observations(events, 3), [0, 1, 0])


def test_observations_with_explicit_phase_follow_the_phase():
    events = np.array([0, 1, 0, 0, 1])
    phase = np.array([0.0, 0.9, 0.95, 0.99, 1.0])  # the event at sample 1 is late in phase
    np.testing.assert_array_equal(observations(events, 2, phase), [0, 1])


def test_arc_length_phase_constant_speed_is_uniform_and_rest_freezes_phase():
    t = np.linspace(0.0, 1.0, 21)
    line = np.column_stack([t, 2 * t, np.zeros_like(t)])
    np.testing.assert_allclose(arc_length_phase(line), uniform_phase(21), atol=1e-12)
    resting = np.vstack([line[:10], np.repeat(line[10:11], 5, axis=0), line[11:]])
    phi = arc_length_phase(resting)
    assert np.all(np.diff(phi) >= 0)
    np.testing.assert_allclose(phi[10:15], phi[10])
    assert phi[0] == 0.0 and phi[-1] == 1.0


def test_event_sequence_times():
    seq = EventSequence(np.array([0, 1, 0, 1]), fps=30.0)
    np.testing.assert_allclose(seq.event_times, [1 / 30, 3 / 30])
    np.testing.assert_array_equal(seq.observations(2), [1, 1])


@pytest.mark.parametrize(
    ("events", "n_states", "error"),
    [
        ([0, 2, 1, 0], 2, InvalidData),
        ([0.5, 1, 0, 0], 2, InvalidData),
        ([[0, 1], [1, 0]], 2, ShapeMismatch),
        ([0, 1, 0], 4, InvalidData),
        ([1], 1, InvalidData),
        ([0, 1, 0, 1], 0, InvalidParameter),
        ([0, 1, 0, 1], 2.0, InvalidParameter),
    ],
)
def test_bad_events_raise(events, n_states, error):
    with pytest.raises(error):
        observations(events, n_states)


def test_bad_phase_and_fps_raise():
    with pytest.raises(InvalidData):
        observations([0, 1, 0], 2, phase=[0.0, 0.7, 0.5])
    with pytest.raises(InvalidData):
        observations([0, 1, 0], 2, phase=[0.1, 0.5, 1.0])
    with pytest.raises(InvalidParameter):
        EventSequence(np.array([0, 1]), fps=0.0)
    with pytest.raises(InvalidData):
        arc_length_phase(np.zeros((5, 3)))
