import mujoco
import numpy as np
import pytest

from core.errors import InvalidParameter
from core.io import KITCHEN_TASKS
from core.sim.kitchen import (
    ACTIONS,
    TASK_OBJECTS,
    KitchenScene,
    hand_pose,
    kinect_noise,
    plan_demo,
    sample_layout,
)


@pytest.fixture(scope="module")
def scenes():
    rng = np.random.default_rng(11)
    out = {}
    for task in KITCHEN_TASKS:
        s = KitchenScene(sample_layout(task, rng))
        s.step(120)
        out[task] = s
    yield out
    for s in out.values():
        s.close()


def test_all_names_exist():
    import core.semantic.vision as v
    import core.sim.kitchen as k
    import core.sim.kitchen.motions as kmotions
    import core.sim.kitchen.plan as kplan
    import core.sim.kitchen.recorder as krecorder
    import core.sim.kitchen_dataset as kd

    for mod in (k, kmotions, kplan, krecorder, kd, v):
        for name in mod.__all__:
            assert hasattr(mod, name), (mod.__name__, name)


def test_unknown_task_is_refused():
    with pytest.raises(InvalidParameter, match="kitchen tasks"):
        sample_layout("laundry", np.random.default_rng(0))


@pytest.mark.parametrize("task", KITCHEN_TASKS)
def test_task_objects_are_in_view(scenes, task):
    s = scenes[task]
    seg = s.render_segmentation()
    for name in TASK_OBJECTS[task]:
        if name in ("milk", "cereal"):
            continue  # parked particles appear only when poured
        assert (seg == s._body(name)).sum() > 100, name


@pytest.mark.parametrize("task", KITCHEN_TASKS)
def test_task_objects_stay_in_view_over_the_placement_ranges(task):
    # the camera is framed on the workspace: no layout the sampler draws may push an object out
    rng = np.random.default_rng(5)
    for _ in range(8):
        s = KitchenScene(sample_layout(task, rng))
        mujoco.mj_forward(s.model, s.data)
        seg = s.render_segmentation()
        for name in TASK_OBJECTS[task]:
            if name not in ("milk", "cereal"):
                body = seg == s._body(name)
                assert body.sum() > 100, name
                rows, cols = np.nonzero(body)  # not cut by the image border
                assert cols.min() > 0 and cols.max() < seg.shape[1] - 1, name
        s.close()


def test_a_cap_turned_on_its_thread_touches_the_bottle():
    s = KitchenScene(sample_layout("bottle", np.random.default_rng(3)))
    s.step(60)
    cap0, _ = s.body_pose("cap")
    bottle, cap = s.group_names.index("bottle"), s.group_names.index("cap")
    quat = np.array([0.0, 1.0, 0.0, 0.0])
    s.set_hand(cap0 + np.array([0.0, 0.0, 0.13]), quat)
    s.step(5)
    s.grasp("cap")
    touching = []
    for rise in (0.003, 0.02):  # one turn's pitch, then lifted off
        s.set_hand(cap0 + np.array([0.0, 0.0, 0.13 + rise]), quat)
        s.step(120)
        assert s.body_pose("cap")[0][2] == pytest.approx(cap0[2] + rise, abs=0.001)
        ncon = s.data.ncon
        geoms = {frozenset((s._groups[s.data.contact.geom1[i]], s._groups[s.data.contact.geom2[i]]))
                 for i in range(ncon)}
        assert frozenset((bottle, cap)) not in geoms  # MuJoCo alone sees a gap
        touching.append(bool(s.contact_matrix()[bottle, cap]))
    s.close()
    assert touching == [True, False]


@pytest.mark.parametrize("task", KITCHEN_TASKS)
def test_objects_rest_on_the_table_before_the_demonstration(scenes, task):
    s = scenes[task]
    g = s.contact_matrix()
    table = s.group_names.index("table")
    first = TASK_OBJECTS[task][0]
    if task == "box":  # the lid rests on the chocolate box
        assert g[s.group_names.index("chocobox"), s.group_names.index("lid")]
    if task != "bottle":  # the bottle is fixed to the table
        assert g[table, s.group_names.index(first)]
    assert not g[0].any()  # the hand starts out of reach


def test_back_projected_depth_of_the_table_lies_on_the_table_plane(scenes):
    """Intrinsics check against MuJoCo's camera pose (an independent reference)."""
    s = scenes["box"]
    _, depth = s.render_rgbd()
    seg = s.render_segmentation()
    table_geom = mujoco.mj_name2id(s.model, mujoco.mjtObj.mjOBJ_GEOM, "table")
    assert s.model.geom_bodyid[table_geom] == 0
    cam = mujoco.mj_name2id(s.model, mujoco.mjtObj.mjOBJ_CAMERA, "kinect")
    c = s.camera
    v, u = np.nonzero((seg == 0) & (depth < 1.2))
    z = depth[v, u]
    x_cam = np.stack([(u - c.cx) * z / c.fx, (v - c.cy) * z / c.fy, z], axis=1)
    # camera frame (x right, y down, z forward) -> MuJoCo camera frame (x right, y up, -z forward)
    x_mj = x_cam * np.array([1.0, -1.0, -1.0])
    world = s.data.cam_xpos[cam] + x_mj @ s.data.cam_xmat[cam].reshape(3, 3).T
    on_table = np.abs(world[:, 2]) < 0.005
    assert on_table.mean() > 0.95


def test_weld_carries_the_grasped_object_with_the_hand(scenes):
    rng = np.random.default_rng(2)
    s = KitchenScene(sample_layout("peg", rng))
    s.step(120)
    p, _ = s.body_pose("peg")
    hand = p + np.array([0.0, 0.0, 0.2])
    quat = np.array([0.0, 1.0, 0.0, 0.0])  # fingers down, forearm up (R_TOP)
    s.set_hand(hand, quat)
    s.step(5)
    s.grasp("peg")
    for k in range(60):
        s.set_hand(hand + np.array([0.0, 0.0, 0.001 * (k + 1)]), quat)
        s.step(1)
    s.step(300)
    assert s.body_pose("peg")[0][2] == pytest.approx(p[2] + 0.06, abs=0.003)
    s.release()
    s.step(600)
    assert s.body_pose("peg")[0][2] == pytest.approx(p[2], abs=0.003)  # fell back down
    s.close()


def test_kinect_noise_grows_with_distance_and_marks_missing_as_zero():
    rng = np.random.default_rng(0)
    near = np.full((120, 160), 0.8, np.float32)
    far = np.full((120, 160), 2.0, np.float32)
    e_near = np.std(kinect_noise(near, rng) - near)
    e_far = np.std(kinect_noise(far, rng) - far)
    assert e_far > 2 * e_near
    assert (kinect_noise(np.full((8, 8), 5.0, np.float32), rng) == 0).all()


@pytest.mark.parametrize("task", KITCHEN_TASKS)
def test_plan_has_three_contiguous_actions_and_varies_with_the_seed(task):
    rng = np.random.default_rng(4)
    layout = sample_layout(task, rng)
    plans = [plan_demo(layout, np.random.default_rng(s)) for s in (1, 2)]
    for plan in plans:
        names = tuple(a for a, _, _ in plan.segments)
        assert names == ACTIONS[task]
        assert plan.segments[0][1] == 0.0 and plan.segments[-1][2] == plan.duration
        for (_, _, e), (_, s, _) in zip(plan.segments, plan.segments[1:], strict=False):
            assert e == s
        ts = [w.t for w in plan.waypoints]
        assert all(b > a for a, b in zip(ts, ts[1:], strict=False))
        first_grasp, last_release = plan.grasps[0][0], plan.grasps[-1][1]
        assert plan.segments[0][2] > first_grasp and plan.segments[2][1] < last_release
    assert plans[0].duration != plans[1].duration


def test_hand_path_is_continuous():
    rng = np.random.default_rng(5)
    plan = plan_demo(sample_layout("bottle", rng), rng)
    t = np.arange(0.0, plan.duration, 1 / 600)
    pos = np.array([hand_pose(plan, x)[0] for x in t])
    step = np.linalg.norm(np.diff(pos, axis=0), axis=1)
    assert step.max() < 3.0 / 600  # below 3 m/s everywhere


# ----------------------------------------------------------------------------- the milk


def test_stream_capsules_join_successive_points():
    from core.sim.kitchen.liquid import capsule_chain

    rng = np.random.default_rng(1)
    points = np.cumsum(rng.uniform(-0.02, 0.02, (8, 3)) + [0, 0, -0.01], axis=0)
    chain = capsule_chain(points)
    assert len(chain) == 7
    for (centre, quat, half), a, b in zip(chain, points[:-1], points[1:], strict=True):
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, quat)
        axis = rot.reshape(3, 3)[:, 2]  # a capsule lies along its local z
        ends = sorted([centre + half * axis, centre - half * axis], key=lambda p: p[2])
        np.testing.assert_allclose(ends, sorted([a, b], key=lambda p: p[2]), atol=1e-9)


def test_stream_breaks_where_its_points_are_far_apart():
    from core.sim.kitchen.liquid import STREAM_MAX_GAP, capsule_chain

    points = np.array([[0, 0, 0.2], [0, 0, 0.18], [0, 0, 0.18 - 2 * STREAM_MAX_GAP],
                       [0, 0, 0.0]])
    assert len(capsule_chain(points)) == 2  # the long link is left out


@pytest.mark.parametrize("n", [1, 10, 70])
def test_pool_holds_the_drops_volume_inside_the_bowl(n):
    from core.sim.kitchen.liquid import DROP_RADIUS, pool_disc

    rng = np.random.default_rng(n)
    landed = rng.uniform(-0.06, 0.06, (n, 2)) + [0.05, 0.1]
    centre, radius, half = pool_disc(landed, np.array([0.05, 0.1]), 0.008, 0.067)
    assert np.pi * radius**2 * 2 * half == pytest.approx(n * 4 / 3 * np.pi * DROP_RADIUS**3)
    assert np.hypot(*(centre[:2] - [0.05, 0.1])) + radius <= 0.067 + 1e-12
    assert centre[2] - half == pytest.approx(0.008)  # it lies on the floor
    assert pool_disc(np.zeros((0, 2)), np.zeros(2), 0.0, 0.067) is None


def test_milk_touches_the_carton_while_it_is_poured_and_the_camera_sees_the_stream():
    s = KitchenScene(sample_layout("milk", np.random.default_rng(2)))
    s.step(60)
    box, _ = s.body_pose("milkbox")
    bowl, _ = s.body_pose("bowl")
    spout = np.array([bowl[0], bowl[1], 0.16])
    rng = np.random.default_rng(0)
    for _ in range(6):  # drops leave the spout towards the bowl
        s.emit(spout, np.array([0.0, 0.0, -0.3]), rng)
        s.step(8)
    mujoco.mj_forward(s.model, s.data)
    s.place_liquid(spout)
    g = s.contact_matrix()
    milk, carton = s.group_names.index("milk"), s.group_names.index("milkbox")
    assert g[milk, carton]  # the stream leaves the carton's spout
    seen = s.render_segmentation()
    stream = seen == s._body("milk_stream")
    assert stream.sum() > 30
    assert not (seen == s._body("milk0")).any()  # the drops themselves are hidden
    s.place_liquid(None)
    assert not s.contact_matrix()[milk, carton]
    s.close()
