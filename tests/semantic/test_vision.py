from dataclasses import replace

import mujoco
import numpy as np
import pytest

from core.errors import InvalidParameter, ShapeMismatch
from core.io import KITCHEN_TASKS, CameraIntrinsics, depth_to_mm
from core.semantic.vision import (
    EventParams,
    SegmentTracker,
    TouchingParams,
    TrackingParams,
    VisionParams,
    back_project,
    event_frames,
    fill_gaps,
    ground_truth_events,
    hold_filter,
    match_events,
    process_frames,
    segment_frame,
    touching_pairs,
)
from core.semantic.vision.hold import runs
from core.semantic.vision.relations import _refine_edges
from core.semantic.vision.segmentation import smooth_depth
from core.sim.kitchen import (
    FINGERTIP,
    R_TOP,
    TASK_OBJECTS,
    KitchenScene,
    kinect_noise,
    plan_demo,
    quat_of_matrix,
    record_demo,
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
EVERY_FRAME = VisionParams(events=EventParams(hold=1, min_track_frames=1))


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


def test_holes_are_filled_from_the_near_side_so_a_thin_object_keeps_its_depth():
    depth = np.full((40, 40), 1.5, np.float32)
    depth[:, 18:21] = 0.8  # a 3 px wide bar in front
    for col in (17, 18, 20, 21):  # the sensor loses half the pixels on both sides of an edge
        depth[col % 2::2, col] = 0.0
    near, far = smooth_depth(depth, "near"), smooth_depth(depth, "far")
    assert np.all(np.abs(near[5:35, 19] - 0.8) < 1e-6)
    assert np.all(np.abs(far[5:35, 19] - 1.5) < 1e-6)  # the far side's fill erases it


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
    res = process_frames(np.stack(frames), np.stack(depths), CAM, EVERY_FRAME)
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
    res = process_frames(np.stack(frames), None, None, EVERY_FRAME)
    assert np.flatnonzero(res.events).tolist() == [5]
    assert res.kinds[5, 2] == 1 and not res.used_depth


def test_touch_ends_move_to_where_the_count_reaches_its_plateau():
    """A count that ramps up over the last millimetres and down after parting: the interval
    shrinks to the frames at or above edge_level x its median, and is never emptied."""
    counts = np.array([0, 3, 6, 40, 42, 41, 40, 12, 4, 0, 0, 5, 6, 5, 0])[:, None]
    touch = counts >= 3
    refined = _refine_edges(touch, counts, 0.5, 300)
    np.testing.assert_array_equal(np.flatnonzero(refined[:, 0]), [3, 4, 5, 6, 11, 12, 13])
    np.testing.assert_array_equal(_refine_edges(touch, counts, 0.0, 300), touch)
    assert not (refined & ~touch).any()  # only ever shrinks


def test_touch_ends_move_no_farther_than_edge_shift():
    """A first contact of a few close pairs, then many while carried: the start moves by at
    most ``shift`` frames, not to where the carrying begins."""
    counts = np.array([0, 6, 6, 6, 6, 6, 6, 6, 40, 40, 40, 40, 40, 40, 40, 40, 40, 6, 0])[:, None]
    touch = counts >= 3
    np.testing.assert_array_equal(np.flatnonzero(_refine_edges(touch, counts, 0.85, 300)),
                                  np.arange(8, 17))
    np.testing.assert_array_equal(np.flatnonzero(_refine_edges(touch, counts, 0.85, 2)),
                                  np.arange(3, 17))


def test_a_touch_seen_across_an_occlusion_edge_lasts_and_does_not_start():
    """The green square touches the red one, then is seen 20 mm in front of it (a hand holding
    an object from the front: their border is an occlusion edge, the contact hidden), then at
    its depth again, then leaves: one touch and one untouch with the keep distance (25 mm),
    two more without it (8 mm). Seen only 20 mm in front from the start, it never touches.

    ``min_touch_pixels`` 7: the segmentation gives a few edge pixels of one square to the other,
    whose 6 border pairs are close at any depth.
    """
    params = replace(EVERY_FRAME, touching=replace(EVERY_FRAME.touching, min_touch_pixels=7))
    plan = [(8, 1.0)] * 3 + [(0, 1.0)] * 8 + [(0, 0.98)] * 8 + [(0, 1.0)] * 8 + [(8, 1.0)] * 4
    frames, depths = zip(*(_two_squares(g, z) for g, z in plan), strict=True)
    rgb, depth = np.stack(frames), np.stack(depths)
    assert np.flatnonzero(process_frames(rgb, depth, CAM, params).events).tolist() == [3, 27]
    short = replace(params, touching=replace(params.touching, keep_distance=0.008))
    assert np.flatnonzero(process_frames(rgb, depth, CAM, short).events).tolist() == [3, 11, 19, 27]
    front = [(8, 1.0)] * 3 + [(0, 0.98)] * 8 + [(8, 1.0)] * 4
    frames, depths = zip(*(_two_squares(g, z) for g, z in front), strict=True)
    assert not process_frames(np.stack(frames), np.stack(depths), CAM, params).events.any()


def _squares_clip(plan: list[tuple[int, float]]) -> tuple[np.ndarray, np.ndarray]:
    frames, depths = zip(*(_two_squares(g, z) for g, z in plan), strict=True)
    return np.stack(frames), np.stack(depths)


def test_a_grasp_whose_close_pairs_flicker_at_first_is_held_a_one_frame_dip_is_not():
    """A touch at one depth (frame 3), 20 mm in front (4), at one depth again (5), then 20 mm in
    front until the squares part (14): its close pairs in 2 of its first 5 frames confirm it,
    so the keep distance holds it from its start (a grasp). A touch at one depth for one frame
    only, then 20 mm in front (a dip, then hovering): unconfirmed, it ends after that frame.
    Holding from the second frame on (the rule before the confirmation) lost the grasp."""
    params = replace(EVERY_FRAME, touching=replace(EVERY_FRAME.touching, min_touch_pixels=7))
    apart, touch, front = (8, 1.0), (0, 1.0), (0, 0.98)
    grasp = _squares_clip([apart] * 3 + [touch, front, touch] + [front] * 8 + [apart] * 4)
    assert np.flatnonzero(process_frames(*grasp, CAM, params).events).tolist() == [3, 14]
    dip = _squares_clip([apart] * 3 + [touch] + [front] * 8 + [apart] * 4)
    assert np.flatnonzero(process_frames(*dip, CAM, params).events).tolist() == [3, 4]
    at_once = replace(params, events=replace(params.events, keep_evidence=1))
    assert np.flatnonzero(process_frames(*dip, CAM, at_once).events).tolist() == [3, 12]


def test_keep_evidence_beyond_its_window_is_refused():
    with pytest.raises(InvalidParameter, match="keep_window"):
        EventParams(keep_evidence=6, keep_window=5)


def test_keep_distance_below_touch_distance_is_refused():
    with pytest.raises(InvalidParameter, match="keep_distance"):
        TouchingParams(touch_distance=0.01, keep_distance=0.005)


def test_bad_inputs_are_refused():
    rgb, depth = _two_squares(0, 1.0)
    with pytest.raises(ShapeMismatch, match="depth"):
        segment_frame(rgb, depth[:10])
    with pytest.raises(InvalidParameter, match="camera"):
        process_frames(rgb[None], depth[None], None)
    with pytest.raises(InvalidParameter, match="hold"):
        EventParams(hold=0)
    with pytest.raises(InvalidParameter, match="depth"):
        VisionParams(touching=replace(VisionParams().touching, depth="guessed"))


def test_match_events_counts_within_tolerance():
    assert match_events(np.array([10, 20]), np.array([12, 40]), 3) == (1, 2, 1, 2)
    assert match_events(np.array([10]), np.array([14]), 3) == (0, 1, 0, 1)
    assert match_events(np.array([], int), np.array([5]), 3) == (0, 0, 0, 1)


# ----------------------------------------------------------------------------- the hold rule


@pytest.mark.parametrize("hold", [2, 3, 5])
def test_hold_rule_leaves_no_short_run_and_keeps_long_runs_where_they_are(hold):
    rng = np.random.default_rng(hold)
    x = rng.random((400, 6)) < 0.3
    y = hold_filter(x, hold)
    for j in range(y.shape[1]):
        start, stop = runs(y[:, j])
        assert len(start) == 1 or (stop - start).min() >= hold
    long = np.repeat(rng.random(40) < 0.5, rng.integers(hold, hold + 6, 40))[:, None]
    np.testing.assert_array_equal(hold_filter(long, hold), long)  # nothing to merge
    np.testing.assert_array_equal(hold_filter(y, hold), y)  # idempotent


def test_one_frame_flicker_is_merged_without_moving_the_real_change():
    x = np.zeros(40, bool)
    x[20:] = True  # the real change at 20
    x[8] = True  # a blip
    x[30] = False  # a dropout
    y = hold_filter(x, 3)
    np.testing.assert_array_equal(np.flatnonzero(np.diff(y.astype(int))) + 1, [20])


def test_gaps_between_sightings_are_filled_but_not_at_the_ends():
    x = np.array([0, 0, 1, 1, 0, 0, 0, 1, 1, 0, 0, 0, 0, 0, 1, 0, 0], bool)[:, None]
    np.testing.assert_array_equal(fill_gaps(x, 3)[:, 0],
                                  np.array([0, 0, 1, 1, 1, 1, 1, 1, 1, 0, 0, 0, 0, 0, 1, 0, 0],
                                           bool))
    np.testing.assert_array_equal(fill_gaps(x, 0), x)


def test_ground_truth_chatter_is_not_an_event():
    contacts = np.zeros((60, 2), np.uint8)
    contacts[30:, 0] = 1  # a real touch at 30
    contacts[12, 1] = 1  # a one-frame contact
    visible = np.full((60, 2), 500)
    visible[40:45, 1] = 0  # unseen for 5 frames: filled
    visible[:5, 0] = 0  # enters at 5
    assert ground_truth_events(contacts, visible).tolist() == [5, 30]
    assert ground_truth_events(contacts, None).tolist() == [30]
    raw = EventParams(hold=1, fill_gap=0)
    assert ground_truth_events(contacts, visible,
                               VisionParams(events=raw)).tolist() == [5, 12, 13, 30, 40, 45]


# ----------------------------------------------------------------------------- tracking


def _square_clip(xs: list[int | None], width: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """A red square of ``width`` px at x positions (None: hidden) on grey, depth 1.0 m / 1.5 m."""
    rgb = np.full((len(xs), 60, 160, 3), 128, np.uint8)
    depth = np.full((len(xs), 60, 160), 1.5, np.float32)
    for k, x in enumerate(xs):
        if x is not None:
            rgb[k, 24:24 + width, x:x + width] = (220, 30, 30)
            depth[k, 24:24 + width, x:x + width] = 1.0
    return rgb, depth


def _track_ids(rgb, depth, params: TrackingParams) -> list[int]:
    """The track id of the square's centre pixel in every frame it is shown."""
    tracker = SegmentTracker(params)
    out = []
    for k in range(rgb.shape[0]):
        labels = segment_frame(rgb[k], depth[k])
        tracks = tracker.update(labels, rgb[k], smooth_depth(depth[k]))
        red = np.argwhere((rgb[k] == (220, 30, 30)).all(axis=2))
        if red.size:
            y, x = red.mean(axis=0).astype(int)
            out.append(int(tracks[labels[y, x]]))
    return out


def test_a_track_survives_a_jump_of_twice_its_width():
    w = 12
    xs = [10] * 6 + [10 + 2 * w] * 6  # it jumps by twice its width: no overlap is left
    rgb, depth = _square_clip(xs, w)
    assert len(set(_track_ids(rgb, depth, TrackingParams()))) == 1
    without = _track_ids(rgb, depth, TrackingParams(reid_frames=0))
    assert len(set(without)) == 2  # overlap alone loses it


def test_a_fast_motion_is_followed_by_prediction():
    w = 12
    xs = list(np.cumsum([4, 6, 8, 10, 12, 14, 16, 16, 16]))  # speeding up to 1.3 widths/frame
    rgb, depth = _square_clip(xs, w)
    assert len(set(_track_ids(rgb, depth, TrackingParams(reid_frames=0)))) == 1
    assert len(set(_track_ids(rgb, depth, TrackingParams(reid_frames=0, predict=False)))) > 1


def test_a_track_is_found_again_after_a_short_occlusion_and_makes_no_event():
    xs = [20] * 40 + [None] * 6 + [26] * 40
    rgb, depth = _square_clip(xs)
    ids = _track_ids(rgb, depth, TrackingParams())
    assert len(set(ids)) == 1
    res = process_frames(rgb, depth, CameraIntrinsics.from_fovy(160, 60, 10.0))
    assert not res.events.any()
    lost = process_frames(rgb, depth, CameraIntrinsics.from_fovy(160, 60, 10.0),
                          VisionParams(tracking=TrackingParams(reid_frames=0)))
    assert lost.events.sum() == 2  # one track leaves, a new one enters


def test_the_pieces_of_an_occluded_object_keep_its_identity():
    rgb = np.full((8, 60, 120, 3), 128, np.uint8)
    depth = np.full((8, 60, 120), 1.5, np.float32)
    rgb[:, 20:40, 10:110] = (30, 60, 200)  # a blue bar at 1.2 m
    depth[:, 20:40, 10:110] = 1.2
    rgb[4:, 10:50, 50:64] = (230, 220, 40)  # a yellow post in front cuts it in two
    depth[4:, 10:50, 50:64] = 0.9

    def bar_ids(params: TrackingParams) -> set[int]:
        tracker = SegmentTracker(params)
        for k in range(8):
            labels = segment_frame(rgb[k], depth[k])
            tracks = tracker.update(labels, rgb[k], smooth_depth(depth[k]))
        return {int(tracks[labels[30, 20]]), int(tracks[labels[30, 100]])}

    assert len(bar_ids(TrackingParams())) == 1
    assert len(bar_ids(TrackingParams(split=False))) == 2


def test_an_object_entering_in_front_of_the_background_is_a_new_track():
    rgb = np.full((6, 60, 80, 3), (200, 200, 190), np.uint8)  # a pale wall at 2 m
    depth = np.full((6, 60, 80), 2.0, np.float32)
    rgb[3:, 20:40, 30:50] = (215, 185, 165)  # a pale hand close to the wall's colour, at 0.8 m
    depth[3:, 20:40, 30:50] = 0.8

    def ids(params: TrackingParams) -> tuple[int, int]:
        tracker = SegmentTracker(params)
        for k in range(6):
            labels = segment_frame(rgb[k], depth[k])
            tracks = tracker.update(labels, rgb[k], smooth_depth(depth[k]))
        return int(tracks[labels[5, 5]]), int(tracks[labels[30, 40]])

    wall, hand = ids(TrackingParams())
    assert wall != hand
    wall, hand = ids(TrackingParams(overlap_depth=10.0))
    assert wall == hand  # without the depth check the hand is taken for a piece of the wall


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


def _hand_over_lid(gaps: list[float], seed: int) -> tuple:
    """The hand (fingers down) over the lid, ``gaps[k]`` [m] above touching in frame k."""
    rng = np.random.default_rng(seed)
    scene = KitchenScene(sample_layout("box", rng))
    scene.step(120)
    lid, _ = scene.body_pose("lid")
    contact_z = lid[2] + 0.007 + FINGERTIP - 0.0008
    quat = quat_of_matrix(R_TOP)
    lid_group = scene.group_names.index("lid")
    frames, depths, contact, truth = [], [], [], []
    for gap in gaps:
        scene.set_hand(np.array([lid[0] + 0.01, lid[1], contact_z + gap]), quat)
        scene.step(20)  # 30 Hz frames, 600 Hz physics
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


def _descent(gap_stop: float) -> list[float]:
    """60 frames of a descent at 0.1 m/s from 5 cm above, stopping ``gap_stop`` above."""
    return [max(0.05 - 0.1 * (k + 1) / 30, gap_stop) for k in range(60)]


def _hand_lid_touch(res, truth, ids) -> np.ndarray:
    """Frames in which the hand object touches the lid object (named by majority pixels)."""
    owner = {}
    for track in np.unique(res.track_map):
        if track == 0:
            continue
        bodies = truth[res.track_map == track]
        owner[track] = np.bincount(bodies[bodies >= 0]).argmax() if (bodies >= 0).any() else -1
    rows = [p for p in range(res.pairs.shape[0])
            if {owner.get(res.pairs[p, 0]), owner.get(res.pairs[p, 1])} == set(ids)]
    return (res.relations[:, rows] == 1).any(axis=1)


def test_a_known_contact_change_gives_exactly_one_event_near_it():
    rgb, depth, contact, truth, ids, cam = _hand_over_lid(_descent(0.0), seed=3)
    change = event_frames(contact[:, None])
    assert change.size == 1  # the ground truth: one touch, kept to the end
    res = process_frames(rgb, depth, cam, keep_track_map=True)
    events = np.flatnonzero(res.events)
    assert events.size == 1 and abs(int(events[0]) - int(change[0])) <= 3, (events, change)
    touch = _hand_lid_touch(res, truth, ids)
    assert touch[events[0]:].all() and not touch[:events[0]].any()


def test_a_contact_that_flickers_for_one_frame_gives_no_event():
    gaps = [0.012] * 25 + [0.0] + [0.012] * 34  # a dip onto the lid for one frame
    rgb, depth, contact, truth, ids, cam = _hand_over_lid(gaps, seed=3)
    assert np.flatnonzero(contact).tolist() == [25]  # the simulator saw the flicker
    res = process_frames(rgb, depth, cam)
    assert not res.events.any()
    every = process_frames(rgb, depth, cam, VisionParams(events=EventParams(hold=1)))
    assert set(np.flatnonzero(every.events)) & {25, 26}  # without the hold rule it is seen


def test_hand_hovering_one_centimetre_above_is_not_a_touch():
    rgb, depth, contact, truth, ids, cam = _hand_over_lid(_descent(0.01), seed=3)
    assert not contact.any()
    res = process_frames(rgb, depth, cam, keep_track_map=True)
    assert not _hand_lid_touch(res, truth, ids).any()


@pytest.fixture(scope="module")
def pour() -> dict:
    """A rendered pour (seed 7, neither a tuning nor an evaluation seed) and its vision."""
    rng = np.random.default_rng(np.random.SeedSequence([7, 0, 0]))
    layout = sample_layout("milk", rng)
    plan = plan_demo(layout, rng)
    scene = KitchenScene(layout)
    clip = record_demo(scene, plan, rng, segmentation=True)
    body = {n: scene._body(n) for n in ("milk_stream", "milk_pool", "milkbox", "bowl")}
    scene.close()
    depth = depth_to_mm(clip.depth).astype(np.float32) * np.float32(1e-3)
    res = process_frames(clip.rgb, depth, scene.camera, keep_track_map=True)
    seg, tmap = clip.segmentation, res.track_map
    stream = seg == body["milk_stream"]
    frames = np.flatnonzero(stream.sum(axis=(1, 2)) >= 40)
    milk = stream | (seg == body["milk_pool"])
    found = 0
    for k in frames:  # the object covering the stream is milk, and covers most of it
        ids, counts = np.unique(tmap[k][stream[k]], return_counts=True)
        best = int(ids[np.argmax(counts)])
        purity = milk[k][tmap[k] == best].mean() if best else 0.0
        found += bool(best and counts.max() >= 0.5 * stream[k].sum() and purity >= 0.8)
    owner = {}
    for t in np.unique(tmap[frames]):
        if t:
            b = np.bincount(seg[frames][tmap[frames] == t].clip(0), minlength=seg.max() + 1)
            owner[int(t)] = int(b.argmax())
    return {"res": res, "body": body, "frames": frames, "found": found, "owner": owner}


def _milk_touches(pour: dict) -> set:
    """The bodies the milk's objects touch in the vision's relations (named by majority)."""
    owner, body = pour["owner"], pour["body"]
    milk_obj = [t for t, b in owner.items() if b in (body["milk_stream"], body["milk_pool"])]
    return {owner.get(int(b)) for a, b in pour["res"].pairs if a in milk_obj} | {
        owner.get(int(a)) for a, b in pour["res"].pairs if b in milk_obj}


def test_the_milk_stream_is_a_thin_object_that_reaches_the_bowl(pour):
    frames = pour["frames"]
    assert frames.size >= 10  # the camera sees a stream while milk is poured
    assert pour["found"] > 0.5 * frames.size, (pour["found"], frames.size)  # most of the pour
    assert pour["body"]["bowl"] in _milk_touches(pour)


@pytest.mark.xfail(strict=True, reason="known limit (docs/experiments/vision.md, the milk "
                   "stream): the stream is one object in 33 of 50 pour frames; at its start "
                   "and at three breaks its pieces are tracks shorter than min_track_frames, "
                   "which are dropped")
def test_the_milk_stream_is_found_in_four_fifths_of_the_pour(pour):
    assert pour["found"] >= 0.8 * pour["frames"].size, (pour["found"], pour["frames"].size)


@pytest.mark.xfail(strict=True, reason="known limit (docs/experiments/vision.md, the milk "
                   "stream): the vision sees the milk touch the bowl, not the carton it "
                   "leaves (the ground truth's milk-carton contact)")
def test_the_milk_stream_touches_the_carton(pour):
    assert pour["body"]["milkbox"] in _milk_touches(pour)
