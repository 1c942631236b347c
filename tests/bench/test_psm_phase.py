"""bench/psm.py's PSM-vs-SEC comparison: the PSM's arc-length phase and its split seeds."""

from __future__ import annotations

import numpy as np

from core.io import Recording
from core.models.frames import frame_positions
from core.semantic import sequence_phase
from tests.bench.loading import load_bench

_bench = load_bench("psm")


def _reference_phase(t: np.ndarray, pos: np.ndarray, fps: float, start: int, end: int
                     ) -> np.ndarray:
    """Arc-length phase of frames start..end-1, by explicit loops: linear interpolation of the
    path at k / fps, chord lengths summed, divided by the total."""
    pts = []
    for k in range(start, end):
        tau = k / fps
        i = 0
        while i + 2 < len(t) and t[i + 1] <= tau:
            i += 1
        w = (tau - t[i]) / (t[i + 1] - t[i])
        pts.append((1 - w) * pos[i] + w * pos[i + 1])
    s = [0.0]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        s.append(s[-1] + float(np.sqrt(np.sum((b - a) ** 2))))
    return np.array(s) / s[-1]


def test_a_segment_is_phased_by_the_arc_length_of_the_path_at_the_frame_times() -> None:
    """The bench's segment path (frame_positions) under the arc-length mapping the PSMs take."""
    rng = np.random.default_rng(3)
    t = np.cumsum(rng.uniform(0.005, 0.015, 400))  # an irregular trajectory clock [s]
    t -= t[0]
    pos = np.cumsum(rng.normal(0, 0.01, (400, 3)), axis=0)
    pos[150:200] = pos[150]  # the hand rests: the phase must stand still there
    fps = 30.0
    n_frames = int(t[-1] * fps)
    rec = Recording(id="phase-0", task="reach", source="generated", fps=fps,
                    frame_count=n_frames, t=t, position=pos)
    for start, end in [(0, n_frames), (10, 70), (40, 61)]:
        got = sequence_phase("arc_length", end - start, frame_positions(rec, start, end))
        want = _reference_phase(t, pos, fps, start, end)
        assert got.shape == (end - start,)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_arc_length_phase_separates_actions_that_differ_only_in_hand_speed() -> None:
    """Two actions with events at the same frames, one hand slow first, one fast first: under
    uniform phase their observations are identical (every test segment ties, and the tie goes
    to the first model), under the path's phase they are told apart."""
    n = 60
    events = np.zeros(n, dtype=np.uint8)
    events[[20, 40]] = 1
    u = np.arange(n) / (n - 1)
    paths = {"slow_first": (u**2)[:, None], "fast_first": np.sqrt(u)[:, None]}  # 1-D hands
    train = {a: [(events, y, None)] * 5 for a, y in paths.items()}
    test = [(a, (events, y, None)) for a, y in paths.items() for _ in range(3)]
    phased = _bench._psm_right(train, test, 10, True)
    uniform = _bench._psm_right(train, test, 10, False)
    assert phased.all()
    assert uniform.tolist() == [True] * 3 + [False] * 3


def test_psm_vs_sec_evaluates_on_seeds_it_was_not_tuned_on_and_not_the_spent_ones() -> None:
    splits = _bench.SPLITS
    assert not set(splits.eval_seeds) & set(splits.tuning_seeds)
    assert not set(splits.eval_seeds) & set(range(1, 11))  # evaluated before the change
    assert len(splits.eval_seeds) >= 5
