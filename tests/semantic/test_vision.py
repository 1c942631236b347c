import mujoco
import numpy as np
import pytest

from core.errors import InvalidParameter, ShapeMismatch
from core.io import KITCHEN_TASKS, CameraIntrinsics, depth_to_mm
from core.semantic.vision import (
    VisionParams,
    back_project,
    event_frames,
    match_events,
    process_frames,
    segment_frame,
    touching_pairs,
)
from core.semantic.vision.relations import _refine_edges
from core.sim.kitchen import (
    FINGERTIP,
    R_TOP,
    TASK_OBJECTS,
    KitchenScene,
    kinect_noise,
    quat_of_matrix,
    sample_layout,
)

# ----------------------------------------------------------------------------- synthetic


def _two_squares(gap_px: int, depth_b: float) -> tuple[np.ndarray, np.ndarray]:
    """Grey background at 1.5 m, a red square at 1.0 m, a green one right of it."""
    rgb = np.full((60, 80, 3), 128, np.uint8)
    depth = np.full((60, 80), 1.5, np.float32)
    rgb[20:40, 10:30] = (220, 30, 30)
    depth[20:40, 10:30] = 1.0
    x0 = 30 + gap_px
    rgb[20:40, x0:x0 + 20] = (30, 200, 40)
    depth[20:40, x0:x0 + 20] = depth_b
    return rgb, depth


CAM = CameraIntrinsics.from_fovy(80, 60, 10.0)  # ~3 mm pixels at 1 m


def test_back_project_inverts_the_pinhole_projection():
    rng = np.random.default_rng(0)
    depth = rng.uniform(0.5, 3.0, (60, 80)).astype(np.float32)
    pts = back_project(depth, CAM)
    u = pts[:, :, 0] * CAM.fx / pts[:, :, 2] + CAM.cx
    v = pts[:, :, 1] * CAM.fy / pts[:, :, 2] + CAM.cy
    np.testing.assert_allclose(u, np.arange(80)[None, :].repeat(60, 0), atol=1e-3)
    np.testing.assert_allclose(v, np.arange(60)[:, None].repeat(80, 1), atol=1e-3)


def test_adjacent_segments_at_one_depth_touch_in_3d():
    rgb, depth = _two_squares(0, 1.0)
    labels = segment_frame(rgb, depth)
    a, b = labels[30, 20], labels[30, 40]
    assert a != b and a > 0 and b > 0
    assert (min(a, b), max(a, b)) in touching_pairs(labels, back_project(depth, CAM))


def test_adjacent_segments_at_different_depths_touch_only_in_2d():
    rgb, depth = _two_squares(0, 1.05)  # 5 cm behind: adjacent in the image only
    labels = segment_frame(rgb, depth)
    pair = tuple(sorted((labels[30, 20], labels[30, 40])))
    assert pair not in touching_pairs(labels, back_project(depth, CAM))
    labels_2d = segment_frame(rgb, None)
    pair_2d = tuple(sorted((labels_2d[30, 20], labels_2d[30, 40])))
    assert pair_2d in touching_pairs(labels_2d, None)  # the documented 2-D fallback


def test_events_mark_touch_and_untouch_frames_of_a_moving_square():
    """The green square steps to the red one, rests, steps away: events exactly there.

    Gaps of 3 px and more are beyond border_reach (2 px); 0 px is contact.
    """
    frames, depths, touching = [], [], []
    gaps = [8, 7, 6, 5, 4, 3, 0, 0, 0, 0, 0, 0, 0, 3, 4, 5, 6, 7, 8, 8, 8]
    for g in gaps:
        rgb, d = _two_squares(g, 1.0)
        frames.append(rgb)
        depths.append(d)
        touching.append(g == 0)
    res = process_frames(np.stack(frames), np.stack(depths), CAM,
                         VisionParams(temporal_window=1, min_track_frames=1))
    truth = event_frames(np.array(touching)[:, None])
    np.testing.assert_array_equal(np.flatnonzero(res.events), truth)
    assert res.relations.shape == (len(gaps), 1)
    assert set(np.unique(res.relations)) == {1, 2}


def test_a_segment_entering_the_view_is_an_appear_event():
    frames = []
    for k in range(10):
        rgb, _ = _two_squares(0, 1.0)
        if k < 5:
            rgb[20:40, 30:50] = 128  # green square not yet there
        frames.append(rgb)
    res = process_frames(np.stack(frames), None, None,
                         VisionParams(temporal_window=1, min_track_frames=1))
    assert np.flatnonzero(res.events).tolist() == [5]
    assert res.kinds[5, 2] == 1 and not res.used_depth


def test_touch_ends_move_to_where_the_count_reaches_its_plateau():
    """A count that ramps up over the last millimetres and down after parting: the interval
    shrinks to the frames at or above edge_level x its median, and is never emptied."""
    counts = np.array([0, 3, 6, 40, 42, 41, 40, 12, 4, 0, 0, 5, 6, 5, 0])[:, None]
    touch = counts >= 3
    refined = _refine_edges(touch, counts, 0.5)
    np.testing.assert_array_equal(np.flatnonzero(refined[:, 0]), [3, 4, 5, 6, 11, 12, 13])
    np.testing.assert_array_equal(_refine_edges(touch, counts, 0.0), touch)
    assert not (refined & ~touch).any()  # only ever shrinks


def test_bad_inputs_are_refused():
    rgb, depth = _two_squares(0, 1.0)
    with pytest.raises(ShapeMismatch, match="depth"):
        segment_frame(rgb, depth[:10])
    with pytest.raises(InvalidParameter, match="camera"):
        process_frames(rgb[None], depth[None], None)
    with pytest.raises(InvalidParameter, match="temporal_window"):
        VisionParams(temporal_window=4)


def test_match_events_counts_within_tolerance():
    assert match_events(np.array([10, 20]), np.array([12, 40]), 3) == (1, 2, 1, 2)
    assert match_events(np.array([10]), np.array([14]), 3) == (0, 1, 0, 1)
    assert match_events(np.array([], int), np.array([5]), 3) == (0, 0, 0, 1)


# ----------------------------------------------------------------------------- rendered


def _noisy(scene: KitchenScene, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    rgb, d = scene.render_rgbd()
    return rgb, depth_to_mm(kinect_noise(d, rng)).astype(np.float32) * np.float32(1e-3)


@pytest.mark.parametrize("task", KITCHEN_TASKS)
def test_segmentation_finds_each_object_in_view(task):
    rng = np.random.default_rng(21)
    scene = KitchenScene(sample_layout(task, rng))
    scene.step(120)
    rgb, depth = _noisy(scene, rng)
    truth = scene.render_segmentation()
    labels = segment_frame(rgb, depth)
    for name in TASK_OBJECTS[task]:
        if name in ("milk", "cereal"):
            continue
        mask = truth == scene._body(name)
        inside = np.bincount(labels[mask], minlength=labels.max() + 1)
        inside[0] = 0
        best = int(inside.argmax())
        purity = inside[best] / (labels == best).sum()
        assert inside[best] >= 0.5 * mask.sum() and purity >= 0.8, (name, inside[best],
                                                                     mask.sum(), purity)
    scene.close()


def _descend(gap_stop: float, seed: int) -> tuple:
    """Hand (fingers down) descends onto the lid at 0.1 m/s, stopping ``gap_stop`` above it."""
    rng = np.random.default_rng(seed)
    scene = KitchenScene(sample_layout("box", rng))
    scene.step(120)
    lid, _ = scene.body_pose("lid")
    contact_z = lid[2] + 0.007 + FINGERTIP - 0.0008
    quat = quat_of_matrix(R_TOP)
    lid_group = scene.group_names.index("lid")
    frames, depths, contact, truth = [], [], [], []
    z = contact_z + 0.08
    for _ in range(60):
        for _ in range(20):  # 30 Hz frames, 600 Hz physics
            z = max(z - 0.1 / 600, contact_z + gap_stop)
            scene.set_hand(np.array([lid[0] + 0.01, lid[1], z]), quat)
            scene.step(1)
        mujoco.mj_forward(scene.model, scene.data)
        rgb, d = _noisy(scene, rng)
        frames.append(rgb)
        depths.append(d)
        contact.append(scene.contact_matrix()[0, lid_group])
        truth.append(scene.render_segmentation())
    ids = scene._body("hand"), scene._body("lid")
    cam = scene.camera
    scene.close()
    return np.stack(frames), np.stack(depths), np.array(contact), np.stack(truth), ids, cam


def _hand_lid_touch(res, truth, ids) -> np.ndarray:
    """Frames in which a hand track touches a lid track (tracks named by majority pixels)."""
    owner = {}
    for track in np.unique(res.track_map):
        if track == 0:
            continue
        bodies = truth[res.track_map == track]
        owner[track] = np.bincount(bodies[bodies >= 0]).argmax() if (bodies >= 0).any() else -1
    rows = [p for p in range(res.pairs.shape[0])
            if {owner.get(res.pairs[p, 0]), owner.get(res.pairs[p, 1])} == set(ids)]
    return (res.relations[:, rows] == 1).any(axis=1)


def test_scripted_touch_is_detected_within_two_frames():
    rgb, depth, contact, truth, ids, cam = _descend(0.0, seed=3)
    assert contact.any() and not contact[0]
    res = process_frames(rgb, depth, cam, keep_track_map=True)
    touch = _hand_lid_touch(res, truth, ids)
    assert touch.any()
    assert abs(int(np.argmax(touch)) - int(np.argmax(contact))) <= 2


def test_hand_hovering_one_centimetre_above_is_not_a_touch():
    rgb, depth, contact, truth, ids, cam = _descend(0.01, seed=3)
    assert not contact.any()
    res = process_frames(rgb, depth, cam, keep_track_map=True)
    assert not _hand_lid_touch(res, truth, ids).any()
