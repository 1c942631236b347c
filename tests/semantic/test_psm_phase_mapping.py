"""A PSM's phase mapping: arc-length PSMs trained and scored against loop references, refusing
sequences without a path, old dicts reading back as uniform, windows phased by their own path."""

from __future__ import annotations

import numpy as np
import pytest

from core.errors import InvalidData, InvalidParameter
from core.semantic import (
    PSM,
    classify,
    log_likelihood,
    path_window_cells,
    score_path_windows,
    top_path_windows,
    train_psm,
    unknown_threshold,
)
from tests.semantic import arc_reference as ref


def _walk(rng: np.random.Generator, n: int) -> np.ndarray:
    """A 3-D hand path of n samples whose speed varies, with a rest (zero steps) in it."""
    steps = rng.gamma(0.6, 1.0, size=(n - 1, 1)) * rng.normal(size=(n - 1, 3))
    rest = rng.integers(0, n // 2)
    steps[rest:rest + n // 4] = 0.0
    return np.concatenate([np.zeros((1, 3)), np.cumsum(steps, axis=0)])


def _data(rng: np.random.Generator, count: int, n_states: int):
    seqs, paths = [], []
    for _ in range(count):
        n = int(rng.integers(n_states, 3 * n_states))
        seqs.append((rng.random(n) < 0.15).astype(np.uint8))
        paths.append(_walk(rng, n))
    return seqs, paths


def test_an_arc_length_psm_trains_and_scores_as_the_loop_reference() -> None:
    rng = np.random.default_rng(3)
    n_states, eps = 6, 0.05
    seqs, paths = _data(rng, 12, n_states)
    psm = train_psm(seqs, n_states, eps, phase="arc_length", paths=paths)
    assert psm.phase == "arc_length"
    obs = [ref.arc_observations(e, y, n_states) for e, y in zip(seqs, paths, strict=True)]
    np.testing.assert_array_equal(psm.counts, np.sum(obs, axis=0))
    p = ref.p_event(obs, eps)
    np.testing.assert_allclose(psm.p_event, p, rtol=0, atol=1e-15)
    uniform = train_psm(seqs, n_states, eps)
    assert not np.array_equal(uniform.counts, psm.counts)  # the data tell the phases apart
    test, test_paths = _data(rng, 10, n_states)
    for e, y in zip(test, test_paths, strict=True):
        want = ref.log_likelihood(p, ref.arc_observations(e, y, n_states))
        assert log_likelihood(psm, e, path=y) == pytest.approx(want, abs=1e-12)
        assert psm.log_likelihood(e, path=y) == pytest.approx(want, abs=1e-12)
    back = PSM.from_dict(psm.to_dict())
    assert back.phase == "arc_length" and back.to_dict() == psm.to_dict()


def test_classify_gives_each_psm_its_own_phase() -> None:
    rng = np.random.default_rng(4)
    seqs, paths = _data(rng, 8, 5)
    arc = train_psm(seqs, 5, phase="arc_length", paths=paths)
    uni = train_psm(seqs[:4], 5)
    e, y = seqs[5], paths[5]
    got = classify({"arc": arc, "uni": uni}, e, path=y).log_likelihoods
    assert got == {"arc": log_likelihood(arc, e, path=y), "uni": log_likelihood(uni, e)}
    assert unknown_threshold(arc, seqs[:3], paths=paths[:3]) == min(
        log_likelihood(arc, s, path=q) for s, q in zip(seqs[:3], paths[:3], strict=True))


def test_an_arc_length_psm_refuses_a_sequence_without_a_path() -> None:
    rng = np.random.default_rng(5)
    seqs, paths = _data(rng, 4, 5)
    psm = train_psm(seqs, 5, phase="arc_length", paths=paths)
    with pytest.raises(InvalidData, match="hand path"):
        log_likelihood(psm, seqs[0])
    with pytest.raises(InvalidData, match="hand path"):
        classify({"a": psm}, seqs[0])
    with pytest.raises(InvalidData, match="hand path"):
        train_psm(seqs, 5, phase="arc_length")
    with pytest.raises(InvalidData, match="arc length is 0"):
        log_likelihood(psm, seqs[0], path=np.zeros((len(seqs[0]), 3)))
    with pytest.raises(InvalidParameter, match="phase"):
        train_psm(seqs, 5, phase="speed")


def test_an_old_psm_dict_reads_back_uniform() -> None:
    old = {"schema": "psm/1", "n_states": 3, "n_examples": 4, "eps": 0.01, "counts": [3, 0, 3]}
    psm = PSM.from_dict(old)
    assert psm.phase == "uniform"
    e = np.zeros(10, np.uint8)
    e[[1, 7]] = 1
    assert log_likelihood(psm, e) == pytest.approx(ref.log_likelihood([0.75, 0.01, 0.75],
                                                                      [1, 0, 1]))
    with pytest.raises(InvalidParameter, match="phase"):
        PSM.from_dict({**old, "phase": "speed"})
    with pytest.raises(InvalidData, match="keys"):
        PSM.from_dict({**old, "extra": 1})


def test_every_window_is_phased_by_its_own_path() -> None:
    rng = np.random.default_rng(6)
    seqs, paths = _data(rng, 6, 4)
    psm = train_psm(seqs, 4, phase="arc_length", paths=paths)
    t = 70
    events = (rng.random(t) < 0.2).astype(np.uint8)
    path = _walk(rng, t)
    path[30:45] = path[30]  # the hand rests: windows inside have no phase
    got = score_path_windows(psm, events, path, 4, 20)
    p = psm.p_event.tolist()
    want = {}
    for length in range(4, 21):
        for s in range(t - length + 1):
            y = path[s:s + length]
            if np.any(np.diff(y, axis=0)):
                want[(s, s + length)] = ref.log_likelihood(
                    p, ref.arc_observations(events[s:s + length], y, 4))
    assert len(got) == len(want) < path_window_cells(t, 4, 20)
    for s, e, v in got.as_tuples():
        assert v == pytest.approx(want[(s, e)], abs=1e-12)
    top = top_path_windows(psm, events, path, 4, 20, 7)
    assert top.as_tuples() == got.top(7).as_tuples()
    assert path_window_cells(t, 4, 20) == sum((t - n + 1) * n for n in range(4, 21))


def test_the_extraction_filter_phases_an_arc_length_psm_by_each_window_path() -> None:
    from core.recognition.hypotheses import psm_hypotheses

    rng = np.random.default_rng(7)
    seqs, paths = _data(rng, 6, 4)
    psm = train_psm(seqs, 4, phase="arc_length", paths=paths)
    events = (rng.random(120) < 0.2).astype(np.uint8)
    path = _walk(rng, 120)
    p = psm.p_event.tolist()
    want = sorted(ref.log_likelihood(p, ref.arc_observations(events[s:s + n], path[s:s + n], 4))
                  for n in range(6, 13) for s in range(120 - n + 1)
                  if np.any(np.diff(path[s:s + n], axis=0)))[::-1]
    for cells in (10**6, 100):  # one pass, and chunks of starts; k: every window
        got = psm_hypotheses(psm, events, 6, 12, len(want), "top", max_cells=cells, path=path)
        np.testing.assert_allclose(got.scores, want, atol=1e-12)
    with pytest.raises(InvalidData, match="path"):
        psm_hypotheses(psm, events, 6, 12, 30, "top")
