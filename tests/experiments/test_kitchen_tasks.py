"""Kitchen experiment on small synthetic recordings: split, extraction quality, JSON, plots."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from core.config import config_to_dict, make_config, unbounded_fields
from core.errors import ExperimentError, InvalidData, InvalidParameter
from core.experiments.kitchen import (
    METHODS,
    CvConfig,
    KitchenConfig,
    PhmmConfig,
    frame_positions,
    plot_kitchen,
    run_kitchen,
)
from core.io import Recording, Segment, save_recording

FPS, RATE = 30.0, 100.0
HOME = np.array([0.0, -0.4, 0.3])
AWAY = np.array([-0.3, -0.3, 0.4])


def _min_jerk(a: np.ndarray, b: np.ndarray, n: int) -> np.ndarray:
    s = np.linspace(0.0, 1.0, n)[:, None]
    return a + (b - a) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def _synthetic(task: str, index: int, rng: np.random.Generator) -> Recording:
    """Reach HOME -> object, a loop over the object (the main action), withdraw to AWAY.

    Events (frame clock): hand appears, grasp, a few during the main action, release,
    hand leaves, plus 1 % noise. Hand path at 100 Hz with 3 mm noise.
    """
    theta = rng.uniform([0.1, -0.1, 0.05], [0.3, 0.1, 0.1])
    lengths = rng.integers(35, 55, size=3)  # frames per action
    cuts = np.concatenate([[0], np.cumsum(lengths)])
    n_frames = int(cuts[-1])
    t = np.arange(int(n_frames / FPS * RATE) + 1) / RATE
    k = t * FPS  # time on the frame clock
    reach = _min_jerk(HOME, theta, 50)
    loop_s = np.linspace(0, 2 * np.pi, 50)[:, None]
    main = theta + 0.08 * np.hstack([np.sin(loop_s), 1 - np.cos(loop_s), np.sin(loop_s) ** 2])
    withdraw = _min_jerk(theta, AWAY, 50)
    position = np.empty((t.shape[0], 3))
    for j, path in enumerate((reach, main, withdraw)):
        inside = (k >= cuts[j]) & (k < cuts[j + 1]) if j < 2 else k >= cuts[j]
        u = np.clip((k[inside] - cuts[j]) / lengths[j], 0, 1) * (len(path) - 1)
        position[inside] = np.stack([np.interp(u, np.arange(len(path)), path[:, d])
                                     for d in range(3)], axis=1)
    position += 0.003 * rng.standard_normal(position.shape)
    events = (rng.random(n_frames) < 0.01).astype(np.uint8)
    for frame in (3, cuts[1] - 3, cuts[1] + 10, cuts[1] + 20, cuts[2] - 3, n_frames - 4):
        events[int(frame) + int(rng.integers(-2, 3))] = 1
    labels = tuple(Segment(a, int(cuts[j]), int(cuts[j + 1]))
                   for j, a in enumerate(("reach", "main", "withdraw")))
    return Recording(id=f"{task}-{index:03d}", task=task, source="generated", fps=FPS,
                     frame_count=n_frames, labels=labels, label_source="ground_truth", t=t,
                     position=position, object_position=theta, events=events)


@pytest.fixture(scope="module")
def recordings(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("kitchen")
    rng = np.random.default_rng(0)
    for task in ("milk", "peg"):
        for i in range(8):
            save_recording(root, _synthetic(task, i, rng))
    return root


@pytest.fixture(scope="module")
def result(recordings: Path):
    config = KitchenConfig(recordings_dir=str(recordings), tasks=("milk", "peg"),
                           phmm=PhmmConfig(n_states=6, em_iterations=15), cv=CvConfig(folds=0))
    steps = []
    out = run_kitchen(config, on_progress=lambda step, m: steps.append((step, m)))
    return out, steps


def test_split_is_seeded_three_quarters_and_disjoint(result) -> None:
    out, steps = result
    for task in out.tasks:
        assert len(task.train_ids) == 6 and len(task.test_ids) == 2  # round(0.75 * 8)
        assert not set(task.train_ids) & set(task.test_ids)
        assert all(i.startswith(task.task) for i in task.train_ids + task.test_ids)
    assert [s for s, _ in steps] == [1, 2, 3, 4]


def test_planted_actions_are_extracted(result) -> None:
    """Each action is found within a few frames of its labels on this clean data.

    Bound: 5 frames at either end of each segment (tests/recognition) gives Eq. (76) per
    action >= 1 - 10 / T, T >= 105 frames here, so >= 0.9; we ask for 0.85 for the mean.
    """
    out, _ = result
    for task in out.tasks:
        assert task.accuracy["hierarchical"] >= 0.85, task.accuracy
        for rec in task.recordings:
            assert set(rec.found["hierarchical"]) == {"reach", "main", "withdraw"}
    for method in METHODS:
        assert 0.0 <= out.accuracy[method] <= 1.0


def test_confusion_has_one_row_per_held_out_segment_and_one_column_per_model(result) -> None:
    out, _ = result
    assert out.confusion.shape == (2 * 2 * 3, 2 * 3)
    rows = np.array(out.confusion_rows)
    cols = list(out.confusion_columns)
    own = np.array([cols.index(r) for r in rows])
    # a held-out segment fits its own action's model better than the other actions' of its task
    for r, c in enumerate(own):
        task = rows[r].split("/")[0]
        task_cols = [j for j, name in enumerate(cols) if name.split("/")[0] == task]
        assert out.confusion[r, c] == out.confusion[r, task_cols].max()


def test_result_is_json_safe_and_replays_from_the_seed(result, recordings: Path) -> None:
    out, _ = result
    text = json.dumps(out.to_dict())
    again = run_kitchen(make_config(KitchenConfig, {**out.config, "tasks": ("milk",)}))
    first = json.loads(text)["tasks"][0]
    second = json.loads(json.dumps(again.to_dict()))["tasks"][0]
    for rec in first["recordings"] + second["recordings"]:
        rec.pop("milliseconds")  # wall-clock timings are the only thing that may differ
    assert second == first


def test_plots_are_png_files(result, tmp_path: Path) -> None:
    out, _ = result
    paths = plot_kitchen(out, tmp_path)
    assert len(paths) == 3 + len(out.tasks)
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_frame_positions_interpolate_the_100hz_path() -> None:
    t = np.arange(301) / RATE
    rec = Recording(id="milk-x", task="milk", source="generated", fps=FPS, frame_count=90,
                    t=t, position=np.stack([t, 2 * t, -t], axis=1),
                    object_position=np.zeros(3), events=np.zeros(90, np.uint8))
    frames = np.arange(90) / FPS
    np.testing.assert_allclose(frame_positions(rec), np.stack([frames, 2 * frames, -frames], 1),
                               atol=1e-12)


def test_bad_config_raises(tmp_path: Path) -> None:
    with pytest.raises(InvalidParameter, match="train_fraction"):
        KitchenConfig(train_fraction=1.0)
    with pytest.raises(InvalidParameter, match="tasks"):
        KitchenConfig(tasks=("soup",))
    with pytest.raises(ExperimentError, match="no recordings"):
        run_kitchen(KitchenConfig(recordings_dir=str(tmp_path)))


def test_cross_validation_picks_from_the_grid_using_training_recordings_only(
    recordings: Path,
) -> None:
    config = make_config(KitchenConfig, {
        "recordings_dir": str(recordings), "tasks": ["peg"], "phmm.em_iterations": 10,
        "cv": {"folds": 2, "phmm_states": [4, 6], "covar_reg": [1e-5]}})
    task = run_kitchen(config).tasks[0]
    assert set(task.cv_accuracy) == {"S=4,c=1e-05", "S=6,c=1e-05"}
    best = max(task.cv_accuracy, key=task.cv_accuracy.get)
    assert best == f"S={int(task.chosen['n_phmm_states'])},c={task.chosen['covar_reg']:g}"
    # the held-out recordings are those of the run without CV: CV never touches them
    plain = run_kitchen(make_config(KitchenConfig, {
        "recordings_dir": str(recordings), "tasks": ["peg"], "phmm.em_iterations": 10,
        "cv.folds": 0})).tasks[0]
    assert task.test_ids == plain.test_ids


def test_every_config_field_declares_its_bounds() -> None:
    assert unbounded_fields(KitchenConfig) == []


def test_nested_and_dotted_configs_round_trip() -> None:
    nested = {"seed": 4, "tasks": ["milk", "box"], "phmm": {"n_states": 6, "covar_reg": 1e-4},
              "extraction": {"score": "per_sample", "refine": False},
              "cv": {"folds": 2, "phmm_states": [4, 8]}, "recordings_dir": "/data/kitchen-2"}
    dotted = {"seed": "4", "tasks": "milk,box", "phmm.n_states": "6", "phmm.covar_reg": "1e-4",
              "extraction.score": "per_sample", "extraction.refine": "false",
              "cv.folds": "2", "cv.phmm_states": "4,8", "recordings_dir": "/data/kitchen-2"}
    config = make_config(KitchenConfig, nested)
    assert make_config(KitchenConfig, dotted) == config
    assert make_config(KitchenConfig, config_to_dict(config)) == config
    assert config.cv.covar_reg == (1e-5, 1e-4) and config.psm.n_states is None  # defaults kept
    assert config.psm.phase == "uniform"
    assert make_config(KitchenConfig, config_to_dict(KitchenConfig())) == KitchenConfig()


@pytest.mark.parametrize(("values", "words"), [
    ({"train_fraction": 1.0}, ["train_fraction", "< 1.0"]),
    ({"tasks": ["soup"]}, ["tasks[0]", "one of", "'milk'"]),
    ({"tasks": []}, ["tasks has 0 items", "at least 1"]),
    ({"phmm.n_states": 0}, ["phmm.n_states", ">= 1", "got 0"]),
    ({"phmm": {"covar_reg": -1e-5}}, ["phmm.covar_reg", ">= 0.0"]),
    ({"psm.n_states": 1000}, ["psm.n_states", "<= 100"]),
    ({"extraction.length_margin": 1.0}, ["extraction.length_margin", "< 1.0"]),
    ({"extraction.score": "best"}, ["extraction.score", "one of", "'background'"]),
    ({"cv.folds": 1}, ["cv.folds", "0 (off) or >= 2"]),
    ({"cv.folds": -1}, ["cv.folds", ">= 0"]),
    ({"cv.phmm_states": [4, 0]}, ["cv.phmm_states[1]", ">= 1"]),
    ({"cv": {"folds": 3, "covar_reg": []}}, ["cv.covar_reg", "non-empty"]),
    ({"recordings_dir": "/data/kitchen;rm -rf"}, ["recordings_dir", "must match"]),
    ({"recordings_dir": "/" + "a" * 1100}, ["recordings_dir", "at most 1024"]),
])
def test_out_of_bounds_values_name_the_path_and_the_bound(values: dict, words: list) -> None:
    with pytest.raises(InvalidParameter) as info:
        make_config(KitchenConfig, values)
    for word in words:
        assert word in str(info.value)


def test_the_psm_phase_and_its_states_follow_the_config_and_the_rule(recordings: Path) -> None:
    """Unset N_s is the product's rule: 10 under uniform phase, 25 under arc length lowered to
    the shortest training segment; a given N_s is kept; an arc-length PSM scores a segment only
    with its path."""
    from core.experiments.kitchen import load_task_recordings, train_task_models
    from core.semantic.psm import log_likelihood

    recs = load_task_recordings(recordings, "milk")
    actions = ("reach", "main", "withdraw")
    shortest = {a: min(s.end - s.start for r in recs for s in r.labels if s.action == a)
                for a in actions}
    base = KitchenConfig(phmm=PhmmConfig(n_states=4, em_iterations=2), cv=CvConfig(folds=0))
    uniform = train_task_models(recs, actions, base)
    arc = train_task_models(recs, actions, make_config(KitchenConfig, {
        **config_to_dict(base), "psm": {"phase": "arc_length"}}))
    given = train_task_models(recs, actions, make_config(KitchenConfig, {
        **config_to_dict(base), "psm": {"phase": "arc_length", "n_states": 12}}))
    seg = recs[0].labels[1]
    x = frame_positions(recs[0])[seg.start:seg.end]
    for a in actions:
        assert uniform[a].psm.phase == "uniform" and uniform[a].psm.n_states == 10
        assert arc[a].psm.phase == "arc_length"
        assert arc[a].psm.n_states == min(25, max(10, shortest[a]))
        assert given[a].psm.n_states == 12
    events = recs[0].events[seg.start:seg.end]
    with pytest.raises(InvalidData, match="path"):
        log_likelihood(arc["main"].psm, events)
    assert np.isfinite(log_likelihood(arc["main"].psm, events, path=x))
