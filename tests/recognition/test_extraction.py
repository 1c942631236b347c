"""Hierarchical extraction: the batched forward equals the plain one; a planted action is found."""

from __future__ import annotations

import json

import numpy as np
import pytest

import core.recognition as recognition
from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.recognition import (
    ActionModel,
    Background,
    all_window_log_likelihoods,
    extract_action,
    extract_phmm_only,
    extract_psm_only,
    fast_window_log_likelihoods,
    prefix_log_likelihoods,
    select_hypotheses,
    train_action_model,
    window_log_likelihoods,
)
from core.recognition.scaled_forward import scaled_window_log_likelihoods
from core.trajectory.phmm import PHMM, forward_log, sample_phmm

S, D = 5, 3
HOME = np.array([0.0, -0.4, 0.3])


def _reach_model() -> PHMM:
    """A reach: state means slide from HOME to the object theta, mu_i = a_i theta + (1-a_i) HOME."""
    a = np.linspace(0.0, 1.0, S)
    W = a[:, None, None] * np.eye(D)[None]  # noqa: N806
    b = (1.0 - a)[:, None] * HOME[None]
    transmat = np.diag(np.full(S, 0.85)) + np.diag(np.full(S - 1, 0.15), 1)
    transmat[-1, -1] = 1.0
    return PHMM(np.eye(S)[0], transmat, W, b, np.stack([np.eye(D) * 1e-4] * S))


def _action(rng: np.random.Generator, theta: np.ndarray):
    """One reach (positions, events): the hand appears (an event at its start), grasps (one
    near its end), with few events between."""
    n = int(rng.integers(35, 55))
    model = _reach_model()
    while True:  # the reach must end at the object (last state), as a real one does
        x, states = sample_phmm(model, theta, n, rng)
        if states[-1] == S - 1:
            break
    events = (rng.random(n) < 0.02).astype(np.uint8)
    events[int(rng.integers(0, 3))] = 1
    events[n - 1 - int(rng.integers(0, 3))] = 1
    return x, events


def _recording(rng: np.random.Generator):
    """Wander far away, reach, then carry the object off (another motion); truth = the reach."""
    theta = rng.uniform([0.3, -0.1, 0.0], [0.5, 0.1, 0.1])
    before = int(rng.integers(40, 80))
    after = int(rng.integers(40, 80))
    x_reach, e_reach = _action(rng, theta)
    idle = HOME + np.array([0.0, -0.3, 0.2]) + 0.01 * rng.standard_normal((before, D))
    carry = theta + np.linspace(0, 1, after)[:, None] * np.array([-0.4, 0.8, 0.6])
    carry = carry + 0.01 * rng.standard_normal((after, D))
    x = np.concatenate([idle, x_reach, carry])
    events = np.concatenate([
        (rng.random(before) < 0.005).astype(np.uint8), e_reach,
        (rng.random(after) < 0.005).astype(np.uint8),
    ])
    return x, events, theta, (before, before + len(x_reach))


@pytest.fixture(scope="module")
def reach() -> ActionModel:
    rng = np.random.default_rng(0)
    thetas = rng.uniform([0.3, -0.1, 0.0], [0.5, 0.1, 0.1], size=(20, D))
    segments = [_action(rng, th) for th in thetas]
    frames = np.concatenate([_recording(rng)[0] for _ in range(10)])
    return train_action_model("reach", [e for _, e in segments], [x for x, _ in segments],
                              thetas, Background.fit(frames), n_psm_states=5, n_phmm_states=S,
                              n_iter=20)


def test_batched_prefixes_equal_the_plain_forward_on_each_slice(reach: ActionModel) -> None:
    x, _, theta, _ = _recording(np.random.default_rng(1))
    log_emis = reach.phmm.log_emissions(x, theta)
    starts = np.array([0, 17, len(x) - 5])
    table = prefix_log_likelihoods(reach.phmm, log_emis, starts, 30)
    table_final = prefix_log_likelihoods(reach.phmm, log_emis, starts, 30, final_state=True)
    for r, s in enumerate(starts):
        for length in (1, 2, 13, 30):
            if s + length > len(x):
                assert table[r, length - 1] == -np.inf
                continue
            log_alpha, ll = forward_log(reach.phmm.startprob, reach.phmm.transmat,
                                        log_emis[s : s + length])
            assert table[r, length - 1] == pytest.approx(ll, rel=1e-12, abs=1e-9)
            assert table_final[r, length - 1] == pytest.approx(log_alpha[-1, -1], rel=1e-12,
                                                               abs=1e-9)


def test_all_windows_equal_the_windows_scored_one_by_one(reach: ActionModel) -> None:
    x, _, theta, _ = _recording(np.random.default_rng(2))
    log_emis = reach.phmm.log_emissions(x, theta)
    every = all_window_log_likelihoods(reach.phmm, log_emis, 20, 40)
    lengths = every.ends - every.starts
    assert lengths.min() == 20 and lengths.max() == 40 and every.ends.max() == len(x)
    assert len(every) == sum(len(x) - n + 1 for n in range(20, 41))
    pick = np.random.default_rng(3).choice(len(every), 25, replace=False)
    one_by_one = [reach.phmm.log_likelihood(x[s:e], theta)
                  for s, e in zip(every.starts[pick], every.ends[pick], strict=True)]
    np.testing.assert_allclose(every.scores[pick], one_by_one, rtol=1e-12)
    ours = window_log_likelihoods(reach.phmm, log_emis, every.starts[pick], every.ends[pick])
    np.testing.assert_allclose(ours, one_by_one, rtol=1e-12)


def test_extraction_finds_a_planted_action(reach: ActionModel) -> None:
    """The reach is found within 5 samples at either end in every test recording.

    5 samples: the first state's mean is HOME and the last's the object, each with 1 cm noise,
    and the reach dwells ~1 / 0.15 ~ 7 samples per state: a boundary can shift by part of one
    state's dwell without changing the fit much, but not by a whole state.
    """
    rng = np.random.default_rng(4)
    for _ in range(8):
        x, events, theta, (s, e) = _recording(rng)
        found = extract_action(reach, events, x, theta)
        assert abs(found.start - s) <= 5 and abs(found.end - e) <= 5, (found.start, found.end, s, e)
        assert 1 <= len(found.hypotheses) <= 30
        assert found.score >= np.nanmax(found.hypothesis_scores)  # refinement only improves
        alone = extract_phmm_only(reach, events, x, theta)
        # all windows include the 30 hypotheses (to round-off: two forward algorithms)
        assert alone.score >= found.score - 1e-10 * abs(found.score)


def test_distinct_hypotheses_overlap_little_and_start_with_the_best(reach: ActionModel) -> None:
    _, events, _, _ = _recording(np.random.default_rng(8))
    from core.semantic.subsequence import score_subsequences

    every = score_subsequences(reach.psm, events, reach.min_length, reach.max_length)
    chosen = select_hypotheses(every, 30, "distinct", 0.5)
    best = every.top(1)
    assert (chosen.starts[0], chosen.ends[0]) == (best.starts[0], best.ends[0])
    assert np.all(np.diff(chosen.scores) <= 0)
    for i in range(len(chosen)):
        for j in range(i):
            inter = max(0, min(chosen.ends[i], chosen.ends[j])
                        - max(chosen.starts[i], chosen.starts[j]))
            union = max(chosen.ends[i], chosen.ends[j]) - min(chosen.starts[i], chosen.starts[j])
            assert inter / union <= 0.5
    top = select_hypotheses(every, 30, "top")
    ranked = every.top(len(every))
    idx = _plain_top(ranked, 30)
    assert np.array_equal(top.starts, ranked.starts[idx])
    assert np.array_equal(top.ends, ranked.ends[idx])


def _plain_top(ranked, k: int) -> np.ndarray:
    """The thesis's k best, written out: every window better than the k-th best score, then
    k - (that many) of those tied with it, picks j (m - 1) / (need - 1) rounded half up of
    the m tied (in start, end order; one pick: the first). ``ranked``: every window, best
    first (ties: the earlier start, then end)."""
    from fractions import Fraction

    if k >= len(ranked):
        return np.arange(len(ranked))
    cut = ranked.scores[k - 1]
    better = [i for i in range(len(ranked)) if ranked.scores[i] > cut]
    tied = [i for i in range(len(ranked)) if ranked.scores[i] == cut]
    need = k - len(better)
    if need == 1:
        return np.array(better + tied[:1])
    picks = [int(Fraction(j * (len(tied) - 1), need - 1) + Fraction(1, 2)) for j in range(need)]
    return np.array(better + [tied[p] for p in picks])


def test_psm_only_takes_the_best_semantic_window(reach: ActionModel) -> None:
    x, events, _, _ = _recording(np.random.default_rng(5))
    found = extract_psm_only(reach, events)
    from core.semantic.subsequence import score_subsequences

    every = score_subsequences(reach.psm, events, reach.min_length, reach.max_length)
    assert found.score == every.scores.max()


def test_action_model_round_trips_through_json(reach: ActionModel) -> None:
    back = ActionModel.from_dict(json.loads(json.dumps(reach.to_dict())))
    x, events, theta, _ = _recording(np.random.default_rng(6))
    ours, theirs = extract_action(back, events, x, theta), extract_action(reach, events, x, theta)
    assert (ours.start, ours.end, ours.score) == (theirs.start, theirs.end, theirs.score)


def test_bad_input_raises(reach: ActionModel) -> None:
    x, events, theta, _ = _recording(np.random.default_rng(7))
    with pytest.raises(ShapeMismatch, match="positions"):
        extract_action(reach, events, x[:-1], theta)
    with pytest.raises(InvalidParameter, match="n_hypotheses"):
        extract_action(reach, events, x, theta, n_hypotheses=0)
    with pytest.raises(InvalidData, match="windows"):
        window_log_likelihoods(reach.phmm, reach.phmm.log_emissions(x, theta), [5], [5])


def test_every_name_in_all_exists() -> None:
    assert [n for n in recognition.__all__ if not hasattr(recognition, n)] == []


def test_background_with_competitors_is_the_equal_weight_mixture(reach: ActionModel) -> None:
    from dataclasses import replace

    x, _, theta, _ = _recording(np.random.default_rng(9))
    assert np.array_equal(reach.background_log_density(x, theta), reach.background.log_density(x))
    other = _reach_model()
    mixed = replace(reach, competitors=(other,))
    densities = np.concatenate([np.exp(reach.background.log_density(x))[:, None],
                                np.exp(other.log_emissions(x, theta))], axis=1)
    np.testing.assert_allclose(mixed.background_log_density(x, theta),
                               np.log(densities.mean(axis=1)), rtol=1e-10)
    back = ActionModel.from_dict(json.loads(json.dumps(mixed.to_dict())))
    np.testing.assert_array_equal(back.background_log_density(x, theta),
                                  mixed.background_log_density(x, theta))


def test_fast_windows_equal_the_log_space_reference(reach: ActionModel) -> None:
    """The scaled bidiagonal solves give the log-space forward's values (exact fast path),
    including windows that underflow in the scaled pass (recomputed) and -inf ones."""
    x, _, theta, _ = _recording(np.random.default_rng(10))
    log_emis = reach.phmm.log_emissions(x, theta)
    rng = np.random.default_rng(11)
    starts = rng.integers(0, len(x) - 20, 60)
    ends = np.minimum(starts + rng.integers(1, 120, 60), len(x))
    for final_state in (False, True):
        slow = window_log_likelihoods(reach.phmm, log_emis, starts, ends, final_state)
        fast = fast_window_log_likelihoods(reach.phmm, log_emis, starts, ends, final_state)
        assert np.array_equal(np.isfinite(fast), np.isfinite(slow))
        finite = np.isfinite(slow)
        np.testing.assert_allclose(fast[finite], slow[finite], rtol=1e-11)
    _, bound = scaled_window_log_likelihoods(reach.phmm, log_emis, starts, ends, True)
    assert np.all(bound >= slow - 1e-9)  # the upper bound holds for every window


def test_fast_refinement_equals_the_reference_climb(reach: ActionModel) -> None:
    from core.recognition.refinement import refine, refine_reference
    from core.recognition.scoring import Scorer

    rng = np.random.default_rng(12)
    for _ in range(4):
        x, events, theta, _ = _recording(rng)
        found = extract_action(reach, events, x, theta, refine=False)
        scorer = Scorer.build(reach, x, theta, "background")
        fast = refine(scorer, found.start, found.end, found.score)
        slow = refine_reference(scorer, found.start, found.end, found.score)
        assert fast[:2] == slow[:2]
        assert fast[2] == pytest.approx(slow[2], rel=1e-11)
        exact = scorer.windows(found.hypotheses.starts, found.hypotheses.ends)
        known = ~np.isnan(found.hypothesis_scores)
        np.testing.assert_allclose(found.hypothesis_scores[known], exact[known], rtol=1e-11)
        assert np.all(exact[~known] < found.score)  # the skipped ones cannot win


def _greedy_suppression(ranked, k: int, max_overlap: float) -> np.ndarray:
    """The plain reference: greedy NMS over every window in rank order, at most k indices."""
    keep: list[int] = []
    alive = np.ones(len(ranked), dtype=bool)
    while len(keep) < k and alive.any():
        i = int(np.argmax(alive))  # the best window not suppressed yet
        keep.append(i)
        alive[i] = False
        inter = np.maximum(0, np.minimum(ranked.ends, ranked.ends[i])
                           - np.maximum(ranked.starts, ranked.starts[i]))
        union = (np.maximum(ranked.ends, ranked.ends[i])
                 - np.minimum(ranked.starts, ranked.starts[i]))
        alive &= inter / union <= max_overlap
    return np.array(keep, dtype=np.int64)


def test_distinct_selection_equals_suppression_over_every_window(reach: ActionModel) -> None:
    from core.semantic.subsequence import score_subsequences

    for seed in (13, 14, 15):
        _, events, _, _ = _recording(np.random.default_rng(seed))
        every = score_subsequences(reach.psm, events, reach.min_length, reach.max_length)
        for k in (1, 30, 200):
            ranked = every.top(len(every))
            idx = _greedy_suppression(ranked, k, 0.5)
            fast = select_hypotheses(every, k, "distinct", 0.5)
            assert np.array_equal(fast.starts, ranked.starts[idx])
            assert np.array_equal(fast.ends, ranked.ends[idx])


def test_fast_windows_of_a_general_transmat_are_the_reference(reach: ActionModel) -> None:
    from dataclasses import replace

    x, _, theta, _ = _recording(np.random.default_rng(16))
    a = np.full((S, S), 0.02) + np.eye(S) * (1.0 - 0.02 * S)
    general = replace(reach.phmm, transmat=a, topology="ergodic")
    log_emis = general.log_emissions(x, theta)
    starts, ends = np.array([0, 30, 50]), np.array([40, 90, 60])
    np.testing.assert_array_equal(
        fast_window_log_likelihoods(general, log_emis, starts, ends),
        window_log_likelihoods(general, log_emis, starts, ends))
    with pytest.raises(InvalidParameter, match="bidiagonal"):
        scaled_window_log_likelihoods(general, log_emis, starts, ends)


def test_scaled_prefixes_equal_the_log_space_prefixes(reach: ActionModel) -> None:
    """Every (start, length) of the scaled prefix table equals the log-space batched pass where
    it is resolved, bounds it where not, and is -inf exactly where the window leaves [0, T)."""
    from core.recognition.scaled_forward import scaled_prefix_log_likelihoods

    x, _, theta, _ = _recording(np.random.default_rng(17))
    log_emis = reach.phmm.log_emissions(x, theta)
    first, last, longest = 5, len(x) - 3, 90  # three blocks of 64 starts or fewer
    for final_state in (False, True):
        slow = prefix_log_likelihoods(reach.phmm, log_emis, np.arange(first, last + 1), longest,
                                      final_state)
        fast, bound = scaled_prefix_log_likelihoods(reach.phmm, log_emis, first, last, longest,
                                                    final_state)
        assert fast.shape == slow.shape
        np.testing.assert_array_equal(np.isneginf(fast), np.isneginf(slow) & ~np.isnan(fast))
        known = np.isfinite(fast)
        assert known.sum() > 500  # the comparison is not vacuous
        np.testing.assert_allclose(fast[known], slow[known], rtol=1e-11)
        finite = np.isfinite(slow)
        assert np.all(bound[finite] >= slow[finite] - 1e-9)
        assert np.all(np.isneginf(bound[~np.isfinite(slow) & np.isneginf(fast)]))
        whole, _ = scaled_prefix_log_likelihoods(reach.phmm, log_emis, first, last, longest,
                                                 final_state, block=10 ** 6)
        both = np.isfinite(whole) & known
        assert both.sum() > 0.9 * known.sum()  # blocks resolve what one solve does
        np.testing.assert_allclose(fast[both], whole[both], rtol=1e-11)
    with pytest.raises(InvalidParameter):
        scaled_prefix_log_likelihoods(reach.phmm, log_emis, 10, 5, longest)


def test_phmm_only_equals_the_log_space_search_over_every_window(reach: ActionModel) -> None:
    """The fast PHMM-only baseline (scaled band, exact where it could win) returns the window
    and score of the plain log-space search over every window."""
    from core.recognition.extraction import phmm_only_reference
    from core.recognition.scoring import Scorer

    rng = np.random.default_rng(18)
    for score in ("background", "per_sample"):
        for _ in range(3):
            x, events, theta, _ = _recording(rng)
            fast = extract_phmm_only(reach, events, x, theta, score)
            start, end, value = phmm_only_reference(Scorer.build(reach, x, theta, score))
            assert (fast.start, fast.end) == (start, end)
            assert fast.score == pytest.approx(value, rel=1e-11, abs=1e-9)
            slow = extract_phmm_only(reach, events, x, theta, score, kernel="log")
            assert (slow.start, slow.end, slow.score) == (start, end, value)
    with pytest.raises(InvalidParameter, match="kernel"):
        extract_phmm_only(reach, events, x, theta, kernel="fast")


def test_phmm_only_of_a_general_transmat_uses_the_reference(reach: ActionModel) -> None:
    from dataclasses import replace

    from core.recognition.extraction import phmm_only_reference
    from core.recognition.scoring import Scorer

    a = np.full((S, S), 0.02) + np.eye(S) * (1.0 - 0.02 * S)
    general = replace(reach, phmm=replace(reach.phmm, transmat=a, topology="ergodic"),
                      final_state=False)
    x, events, theta, _ = _recording(np.random.default_rng(19))
    found = extract_phmm_only(general, events, x, theta)
    ref = phmm_only_reference(Scorer.build(general, x, theta, "background"))
    assert (found.start, found.end, found.score) == ref


def _plain_score(model: ActionModel, x: np.ndarray, theta: np.ndarray, start: int,
                 end: int) -> tuple[float, float]:
    """A window's background score and PHMM log-likelihood, computed plainly on its own slice:
    the log-space forward (paths ending in the last state) minus the background's log density
    summed over the window."""
    window = x[start:end]
    log_alpha, _ = forward_log(model.phmm.startprob, model.phmm.transmat,
                               model.phmm.log_emissions(window, theta))
    ll = float(log_alpha[-1, -1])
    return ll - float(model.background_log_density(window, theta).sum()), ll


def _plain_extraction(model: ActionModel, events: np.ndarray, x: np.ndarray, theta: np.ndarray,
                      selection: str) -> tuple[list[tuple[int, int]], int, int, float]:
    """The hierarchy written out plainly: the PSM's 30 windows (every window ranked, the plain
    greedy suppression for "distinct"), each scored on its own slice, the best one, then the
    climb over every window within one PSM bin (ties: the earlier start, then end)."""
    from core.semantic.subsequence import score_subsequences

    ranked = score_subsequences(model.psm, events, model.min_length, model.max_length)
    ranked = ranked.top(len(ranked))
    pick = (_greedy_suppression(ranked, 30, 0.5) if selection == "distinct"
            else _plain_top(ranked, 30))
    hyps = [(int(ranked.starts[i]), int(ranked.ends[i])) for i in pick]
    scores = [_plain_score(model, x, theta, s, e)[0] for s, e in hyps]
    k = int(np.argmax(scores))
    (start, end), value, n = hyps[k], scores[k], len(x)
    while True:
        w = -(-(end - start) // model.psm.n_states)
        best = (start, end, -np.inf)
        for s in range(max(0, start - w), min(n - model.min_length, start + w) + 1):
            for e in range(end - w, end + w + 1):
                if model.min_length <= e - s <= model.max_length and e <= n:
                    v = _plain_score(model, x, theta, s, e)[0]
                    if v > best[2]:
                        best = (s, e, v)
        if not best[2] > value:
            return hyps, start, end, value
        start, end, value = best


def test_hierarchy_equals_the_plain_computation(reach: ActionModel) -> None:
    """extract_action (the selection without a full sort, one scaled pass per climb step, the
    likelihood read off the score) returns the plain computation's hypotheses, window, score
    and likelihoods; PHMM-only reports its winner's likelihood and PSM score the same way."""
    from core.semantic.psm import log_likelihood

    rng = np.random.default_rng(20)
    moved = 0
    for selection in ("distinct", "top"):
        for _ in range(2):
            x, events, theta, _ = _recording(rng)
            found = extract_action(reach, events, x, theta, 30, "background", selection, True)
            hyps, start, end, value = _plain_extraction(reach, events, x, theta, selection)
            assert list(zip(found.hypotheses.starts.tolist(), found.hypotheses.ends.tolist(),
                            strict=True)) == hyps
            assert (found.start, found.end) == (start, end)
            assert found.score == pytest.approx(value, rel=1e-9)
            assert found.log_likelihood == pytest.approx(
                _plain_score(reach, x, theta, start, end)[1], rel=1e-9)
            assert found.psm_score == pytest.approx(log_likelihood(reach.psm, events[start:end]),
                                                    rel=1e-12)
            exact = [_plain_score(reach, x, theta, s, e)[0] for s, e in hyps]
            known = ~np.isnan(found.hypothesis_scores)
            np.testing.assert_allclose(found.hypothesis_scores[known], np.array(exact)[known],
                                       rtol=1e-9)
            moved += (start, end) not in hyps
            alone = extract_phmm_only(reach, events, x, theta)
            assert alone.log_likelihood == pytest.approx(
                _plain_score(reach, x, theta, alone.start, alone.end)[1], rel=1e-9)
            assert alone.psm_score == pytest.approx(
                log_likelihood(reach.psm, events[alone.start:alone.end]), rel=1e-12)
    assert moved >= 1  # the climb was exercised, not only the hypotheses


def test_selections_equal_the_full_ranking_with_or_without_a_rank(reach: ActionModel) -> None:
    from core.semantic.subsequence import SubsequenceScores, score_subsequences

    _, events, _, _ = _recording(np.random.default_rng(21))
    every = score_subsequences(reach.psm, events, reach.min_length, reach.max_length)
    plain = SubsequenceScores(every.starts, every.ends, every.scores)  # no rank key
    ranked = every.top(len(every))
    for k in (1, 7, 30, len(every) + 5):
        for scores in (every, plain):
            top = select_hypotheses(scores, k, "top")
            assert np.array_equal(top.starts, ranked.starts[_plain_top(ranked, k)])
            assert np.array_equal(top.ends, ranked.ends[_plain_top(ranked, k)])
            for overlap in (0.5, 0.3):  # the integer test, the division
                distinct = select_hypotheses(scores, k, "distinct", overlap)
                idx = _greedy_suppression(ranked, k, overlap)
                assert np.array_equal(distinct.starts, ranked.starts[idx])
                assert np.array_equal(distinct.ends, ranked.ends[idx])
    with pytest.raises(InvalidParameter, match="k must"):
        select_hypotheses(every, 0, "top")


def test_windows_the_scaled_pass_leaves_out_cannot_matter(reach: ActionModel) -> None:
    """Many windows underflow in the scaled pass; ``candidates`` scores exactly every one that
    could reach the floor or the best, ``above`` (a climb's step) every one that could be the
    best above the floor, and each leaves out only windows provably below: the argmax and
    "does any beat the floor" are the exact ones, also when nothing resolves and the floor sits
    just under the best window, whose bound is within a few nats of its value."""
    from core.recognition.scoring import Scorer

    x, _, theta, _ = _recording(np.random.default_rng(22))
    scorer = Scorer.build(reach, x, theta, "background")
    ss, ee = np.meshgrid(np.arange(len(x)), np.arange(len(x) + 1), indexing="ij")
    ok = (ee - ss >= reach.min_length) & (ee - ss <= reach.max_length)
    starts, ends = ss[ok], ee[ok]
    exact = scorer.windows(starts, ends)
    scaled, upper = scorer.scaled_scores(starts, ends)
    out = np.isnan(scaled)
    assert out.sum() >= 100  # not vacuous
    gaps = np.where(out & np.isfinite(exact), upper - exact, np.inf)
    j = int(np.argmin(gaps))  # the window left out whose bound is the tightest
    gap = float(gaps[j])
    assert gap < 10  # within a few nats of its value
    pool = out & (exact <= exact[j])  # left out, none better than j
    finite = exact[np.isfinite(exact)]
    cases = [(starts, ends, exact, f) for f in (-np.inf, float(np.quantile(finite, 0.9)),
                                                 float(finite.max()) + 1.0)]
    cases.append((starts[pool], ends[pool], exact[pool], float(exact[j] - gap / 2)))
    for s, e, ref, floor in cases:
        for how in ("candidates", "above"):
            got = getattr(scorer, how)(s, e, floor)
            known = ~np.isnan(got)
            np.testing.assert_allclose(got[known], ref[known], rtol=1e-9)
            best = float(got[known].max()) if known.any() else -np.inf
            level = min(floor, best) if how == "candidates" else max(floor, best)
            assert np.all(ref[~known] < level)
            assert (best > floor) == (ref.max() > floor)
            if best > floor:
                assert np.argmax(np.where(known, got, -np.inf)) == np.argmax(ref)


def test_rectangle_is_the_step_scoring_of_its_windows(reach: ActionModel) -> None:
    """``Scorer.rectangle`` (a climb step's table) gives every allowed window of a rectangle
    the value ``Scorer.above`` gives it, NaN pattern included, and -inf to every other one (a
    length outside [min_length, max_length] or no window at all); among the rectangles tried,
    ones whose best windows the scaled pass leaves out."""
    from core.recognition.scoring import Scorer

    x, _, theta, _ = _recording(np.random.default_rng(22))
    scorer = Scorer.build(reach, x, theta, "background")
    n, lo, hi = len(x), reach.min_length, reach.max_length
    hard = 0
    for first in range(0, n - lo, 7):
        last, end_lo, end_hi = min(first + 10, n - lo), first + lo - 3, min(n, first + hi + 13)
        ss, ee = np.meshgrid(np.arange(first, last + 1), np.arange(end_lo, end_hi + 1),
                             indexing="ij")
        allowed = (ee - ss >= lo) & (ee - ss <= hi)
        scaled, upper = scorer.scaled_scores(ss[allowed], ee[allowed])
        best = float(np.nanmax(scaled)) if not np.isnan(scaled).all() else -np.inf
        loose = upper[np.isnan(scaled) & (upper > best)]
        hard += loose.size > 0
        for floor in (-np.inf, float(np.median(loose)) if loose.size else best + 1.0):
            table = scorer.rectangle(first, last, end_lo, end_hi, floor)
            assert table.shape == ss.shape
            assert np.all(np.isneginf(table[~allowed]))
            np.testing.assert_array_equal(table[allowed],
                                          scorer.above(ss[allowed], ee[allowed], floor))
    assert hard >= 2  # not vacuous: some rectangles had to be resolved in log space


def test_top_spreads_the_cut_off_ties_in_one_pass_and_in_chunks(reach: ActionModel) -> None:
    """Sparse events tie thousands of windows at the 30th score: every window better than it
    is passed and the rest spread over the tied ones from the first to the last (not the 30
    earliest starts); chunks of starts select exactly the same windows, also where dense
    events spread the 30 best over many scores and chunks."""
    from core.recognition.hypotheses import psm_hypotheses
    from core.semantic.subsequence import score_subsequences

    rng = np.random.default_rng(31)
    lengths = reach.max_length - reach.min_length + 1
    for density in (0.0, 0.01, 0.05, 0.4):
        events = (rng.random(900) < density).astype(np.uint8)
        every = score_subsequences(reach.psm, events, reach.min_length, reach.max_length)
        ranked = every.top(len(every))
        want = _plain_top(ranked, 30)
        tied = np.flatnonzero(ranked.scores == ranked.scores[29])
        if density < 0.1:
            assert tied.size > 30  # the case the rule is for
        else:  # the 30 best at several scores
            assert np.unique(ranked.scores[:30]).size > 1
        for cells in (10**8, 97 * lengths, 250 * lengths):  # one pass; chunks of 97, 250 starts
            got = psm_hypotheses(reach.psm, events, reach.min_length, reach.max_length, 30,
                                 "top", max_cells=cells)
            assert np.array_equal(got.starts, ranked.starts[want])
            assert np.array_equal(got.ends, ranked.ends[want])
            np.testing.assert_array_equal(got.scores, ranked.scores[want])
        if density == 0.0:  # every window ties: the first and the last window are both passed
            assert (got.starts[0], got.ends[0]) == (ranked.starts[0], ranked.ends[0])
            assert (got.starts[-1], got.ends[-1]) == (ranked.starts[-1], ranked.ends[-1])
