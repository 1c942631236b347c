import numpy as np
import pytest

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.semantic import (
    SECClassifier,
    denoise_relations,
    drop_static_rows,
    enforce_single_contact,
    event_chain,
    events_from_relations,
    remove_flicker,
    row_similarity,
    sec_similarity,
)

HAND, CUP, BOWL = 0, 1, 2
PAIRS = np.array([[HAND, CUP], [HAND, BOWL], [CUP, BOWL]])
# Put the cup into the bowl: the hand grasps the cup (frame 2), the bowl appears (3),
# the cup touches the bowl (5), the hand releases the cup (7).
RELATIONS = np.array([
    [2, 2, 1, 1, 1, 1, 1, 2, 2, 2],
    [9, 9, 9, 2, 2, 2, 2, 2, 2, 2],
    [2, 2, 2, 2, 2, 1, 1, 1, 1, 1],
]).T


def test_hand_built_chain_keeps_the_change_columns():
    chain = event_chain(RELATIONS, PAIRS)
    np.testing.assert_array_equal(chain.frames, [0, 2, 3, 5, 7])
    np.testing.assert_array_equal(chain.table, [[2, 1, 1, 1, 2], [9, 9, 2, 2, 2], [2, 2, 2, 1, 1]])
    np.testing.assert_array_equal(events_from_relations(RELATIONS),
                                  [0, 0, 1, 1, 0, 1, 0, 1, 0, 0])
    assert [r.tolist() for r in chain.compressed_rows()] == [[2, 1, 2], [9, 2], [2, 1]]


def test_row_similarity_by_hand():
    assert row_similarity([2, 1, 2], [1, 2]) == pytest.approx(2 / 3)
    assert row_similarity([2, 1], [2, 1]) == 1.0
    assert row_similarity([9, 2], [2, 1]) == 0.0  # equal lengths: one alignment, no match
    assert row_similarity([9, 2], [2, 1, 2]) == pytest.approx(1 / 3)  # shift 1: 2 = 2
    assert row_similarity([1, 1, 1], [2]) == 0.0


def test_similarity_with_itself_and_a_row_permuted_copy_is_maximal():
    chain = event_chain(RELATIONS, PAIRS)
    same = sec_similarity(chain, chain)
    assert (same.spatial, same.temporal) == (1.0, 1.0)
    perm = [2, 0, 1]
    permuted = event_chain(RELATIONS[:, perm], PAIRS[perm])
    s = sec_similarity(chain, permuted)
    assert (s.spatial, s.temporal) == (1.0, 1.0)
    assert sorted(map(tuple, s.row_pairs.tolist())) == [(0, 1), (1, 2), (2, 0)]
    # Slower execution (each column held longer) is the same chain.
    slow = event_chain(np.repeat(RELATIONS, 3, axis=0), PAIRS)
    assert sec_similarity(chain, slow).total == 1.0


def test_a_different_action_is_less_similar():
    chain = event_chain(RELATIONS, PAIRS)
    never_released = RELATIONS.copy()
    never_released[7:, 0] = 1
    other = event_chain(never_released, PAIRS)
    s = sec_similarity(chain, other)
    assert s.spatial < 1.0 and s.temporal < 1.0
    assert sec_similarity(other, chain).spatial == s.spatial  # symmetric


def _stretch(template, rng, min_len=5, max_len=9):
    durations = rng.integers(min_len, max_len + 1, template.shape[1])
    return np.repeat(template.T, durations, axis=0)


def test_denoising_removes_planted_flicker():
    rng = np.random.default_rng(0)
    clean = _stretch(np.array([[2, 1, 1, 1, 2], [9, 9, 2, 2, 2], [2, 2, 2, 1, 1]]), rng)
    noisy = clean.copy()
    t_touch = int(np.flatnonzero(clean[:, 0] == 1)[2])
    noisy[t_touch : t_touch + 2, 0] = 2  # a 2-frame drop-out of the grasp
    noisy[1, 2] = 1  # a 1-frame phantom contact of the cup with the bowl
    np.testing.assert_array_equal(remove_flicker(noisy, PAIRS, 3), clean)
    np.testing.assert_array_equal(remove_flicker(noisy, PAIRS, 1), noisy)
    # With a static row added, the full de-noising gives back the clean chain.
    static = np.full((noisy.shape[0], 1), 2)
    r, p = denoise_relations(np.hstack([noisy, static]), np.vstack([PAIRS, [[CUP, 7]]]), 3, HAND)
    np.testing.assert_array_equal(r, clean)
    np.testing.assert_array_equal(p, PAIRS)


def test_one_hand_touches_at_most_one_object():
    rel = np.full((10, 3), 2)
    rel[2:9, 0] = 1  # hand-cup from frame 2
    rel[5:10, 1] = 1  # hand-bowl from frame 5 (spurious while holding the cup)
    rel[4:8, 2] = 1  # cup-bowl: not a hand pair, untouched
    out = enforce_single_contact(rel, PAIRS, HAND)
    np.testing.assert_array_equal(out[:, 0], rel[:, 0])
    np.testing.assert_array_equal(out[:, 1], [2, 2, 2, 2, 2, 2, 2, 2, 2, 1])
    np.testing.assert_array_equal(out[:, 2], rel[:, 2])
    assert np.all((out[:, :2] == 1).sum(axis=1) <= 1)
    with pytest.raises(InvalidParameter):
        enforce_single_contact(rel, PAIRS, 42)


def test_drop_static_rows():
    rel = np.column_stack([RELATIONS, np.full(10, 9)])
    r, p = drop_static_rows(rel, np.vstack([PAIRS, [[3, 4]]]))
    np.testing.assert_array_equal(r, RELATIONS)
    np.testing.assert_array_equal(p, PAIRS)


def test_sec_classifier_labels_noisy_stretched_demonstrations():
    rng = np.random.default_rng(9)
    templates = {
        "put_in": np.array([[2, 1, 1, 1, 2], [9, 9, 2, 2, 2], [2, 2, 2, 1, 1]]),
        "push_off": np.array([[2, 1, 1, 2, 2], [2, 2, 1, 1, 2], [1, 1, 2, 2, 2]]),
    }

    def demo(template):
        rel = _stretch(template, rng)
        for _ in range(3):  # flicker of 1-2 frames at random places
            t, j = int(rng.integers(1, rel.shape[0] - 3)), int(rng.integers(rel.shape[1]))
            rel[t : t + int(rng.integers(1, 3)), j] = 3 - rel[t, j] if rel[t, j] != 9 else 9
        r, p = denoise_relations(rel, PAIRS, 3)
        return event_chain(r, p)

    clf = SECClassifier({a: [demo(t) for _ in range(4)] for a, t in templates.items()})
    for a, t in templates.items():
        for _ in range(5):
            assert clf.classify(demo(t)) == a


def test_bad_relations_raise():
    bad = RELATIONS.copy()
    bad[4, 1] = 3
    with pytest.raises(InvalidData, match="3"):
        event_chain(bad, PAIRS)
    with pytest.raises(ShapeMismatch):
        event_chain(RELATIONS, PAIRS[:2])
    with pytest.raises(ShapeMismatch):
        event_chain(RELATIONS[:, 0], PAIRS)
    with pytest.raises(InvalidParameter):
        remove_flicker(RELATIONS, PAIRS, 0)
    with pytest.raises(InvalidData):
        SECClassifier({})
