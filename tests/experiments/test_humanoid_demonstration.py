"""The humanoid's demonstration: the data's own rate, the stance placed from the person's."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from core.balance import PARTS, SkeletonTracks, body_poses
from core.balance.stance import ROBOT_LEG_LENGTH
from core.config import make_config
from core.errors import InvalidData
from core.experiments.humanoid import HumanoidConfig, TrackerConfig
from core.experiments.humanoid.demonstration import (
    Demonstrator,
    demonstrated_joints,
    on_clock,
    scripted_demonstrator,
    stream_demonstrator,
)
from core.experiments.humanoid.plant import balanced_references, direct, play
from core.experiments.humanoid.policy import exploration_std, legs_share
from core.experiments.humanoid.scene import motion_scene
from core.motion import parse_bvh
from core.sim.humanoid import FOOT_BODIES, G1_JOINTS, Humanoid
from tests.server.motion_files import standing_bvh

QUIET = TrackerConfig(position_noise=0.0, angle_noise=0.0)


@pytest.fixture(scope="module")
def h():
    return Humanoid()


def test_on_clock_reads_samples_at_their_own_times():
    t = np.arange(121) / 120.0
    x = np.sin(2 * np.pi * 0.5 * t)[:, None]
    out = on_clock(x, 120.0, 30.0)
    assert out.shape == (31, 1)
    np.testing.assert_allclose(out[:, 0], np.sin(2 * np.pi * 0.5 * np.arange(31) / 30.0),
                               atol=1e-12)


def test_120_hz_and_30_hz_capture_give_one_robot_motion_in_time(h):
    config = HumanoidConfig(tracker=QUIET)
    rng = np.random.default_rng(0)
    fast = scripted_demonstrator("waving_squat", rng, QUIET, fps=120.0)
    slow = scripted_demonstrator("waving_squat", rng, QUIET, fps=30.0)
    q_fast = demonstrated_joints(h, fast, config.tracker.filter_cutoff)
    q_slow = demonstrated_joints(h, slow, config.tracker.filter_cutoff)
    assert q_fast.shape == q_slow.shape == (round(8.0 * 30) + 1, 23)  # 8 s, on the 30 Hz clock
    assert np.abs(q_fast - q_slow).max() < 0.03  # [rad] the two filters' discretisations
    runs = [direct(motion_scene(h, d, config))[1] for d in (fast, slow)]
    assert len(runs[0].t) == len(runs[1].t)
    assert np.abs(runs[0].q - runs[1].q).max() < 0.05
    assert np.abs(runs[0].com - runs[1].com).max() < 0.01  # [m]


def _staggered(stagger_angle: float, frames: int = 40, fps: float = 30.0) -> Demonstrator:
    """A person standing still, legs straight, the left leg forward and the right one back."""
    pose = {"torso": Rotation.identity(), "head": Rotation.identity()}
    for s in "lr":
        pose[f"{s}_upper_arm"] = Rotation.identity()
        pose[f"{s}_lower_arm"] = Rotation.from_rotvec([0, -1.2, 0])
    for s, sign in (("l", -1.0), ("r", 1.0)):
        pose[f"{s}_upper_leg"] = Rotation.from_rotvec([0, sign * stagger_angle, 0])
        pose[f"{s}_lower_leg"] = Rotation.identity()
    pos, mats = body_poses(Rotation.identity(), pose)
    quat = Rotation.from_matrix(mats).as_quat(scalar_first=True)
    tracks = SkeletonTracks(fps, PARTS, np.tile(pos, (frames, 1, 1)),
                            np.tile(quat, (frames, 1, 1)), "staggered")
    hips = np.stack([tracks.position[:, PARTS.index(f"{s}_upper_leg")] for s in "lr"], axis=1)
    ankles = np.stack([tracks.position[:, PARTS.index(f"{s}_lower_leg")]
                       - 0.42 * mats[PARTS.index(f"{s}_lower_leg")][:, 2] for s in "lr"], axis=1)
    return Demonstrator("staggered", "test", tracks, hips, ankles)


def _robot_feet(h, qpos):
    import mujoco

    data = mujoco.MjData(h.model)
    data.qpos[:] = qpos
    mujoco.mj_kinematics(h.model, data)
    return h.sole_points(data), [data.xpos[h.model.body(FOOT_BODIES[s]).id] for s in "lr"]


def test_the_stance_is_placed_from_the_demonstrators_feet_within_limits(h):
    demo = _staggered(0.1)  # legs +-0.1 rad: the left ankle 2 (0.85 sin 0.1) = 0.17 m ahead
    person = demo.ankles[0, 0, 0] - demo.ankles[0, 1, 0]
    leg = np.mean(np.linalg.norm(demo.hips[0] - demo.ankles[0], axis=1))
    config = HumanoidConfig()
    scene = motion_scene(h, demo, config)
    soles, feet = _robot_feet(h, scene.qpos0)
    assert np.abs(soles[..., 2]).max() < 1e-6  # all eight sole points on the floor
    stagger = soles[0, :, 0].mean() - soles[1, :, 0].mean()
    assert stagger == pytest.approx(person * ROBOT_LEG_LENGTH / leg, abs=2e-3)
    assert scene.feet.demonstrated[0] == pytest.approx(person, abs=1e-9)
    wide = motion_scene(h, _staggered(0.3), config)  # a lunge beyond the robot's reach
    soles, _ = _robot_feet(h, wide.qpos0)
    assert soles[0, :, 0].mean() - soles[1, :, 0].mean() == pytest.approx(
        config.stance.max_stagger, abs=2e-3)
    measures, rollout = direct(scene)  # standing still, staggered like the person: stays up
    assert not measures.fell and measures.zmp_inside_fraction == 1.0
    parallel = make_config(HumanoidConfig, {"stance.from_demonstrator": False})
    soles, _ = _robot_feet(h, motion_scene(h, demo, parallel).qpos0)
    assert abs(soles[0, :, 0].mean() - soles[1, :, 0].mean()) < 2e-3


def test_a_motion_shorter_than_half_a_second_is_refused(h):
    with pytest.raises(InvalidData, match="lasts 0.37 s; at least 0.5 s"):
        demonstrated_joints(h, _staggered(0.1, frames=12), 3.0)


def test_the_legs_are_explored_when_their_error_dominates():
    rng = np.random.default_rng(1)
    q_d = rng.normal(size=(50, 23))
    legs_off = q_d.copy()
    legs_off[:, :12] += 0.3
    arms_off = q_d.copy()
    arms_off[:, 13:] += 0.1
    assert legs_share(legs_off, q_d) == pytest.approx(1.0)
    assert legs_share(arms_off, q_d) == pytest.approx(0.0)
    config = make_config(HumanoidConfig, {"exploration.legs": 0.0,
                                          "exploration.legs_dominant": 0.5}).exploration
    quiet, explored = exploration_std(config, False), exploration_std(config, True)
    assert quiet[0] == config.std * config.legs == 0.0
    assert explored[0] == config.std * config.legs_dominant > 0.0
    np.testing.assert_array_equal(quiet[1:], explored[1:])
    still = make_config(HumanoidConfig, {"exploration.towards": 0.0}).exploration
    towards = [3 * g for g in range(1, 4)]  # the waist's and the arms' "towards" rows
    assert (exploration_std(still, True)[towards] == 0.0).all()
    assert (explored[towards] == config.std).all()


@pytest.mark.slow
def test_a_person_standing_still_in_a_staggered_stance_the_balanced_transfer_stands(h):
    # a BVH of a person standing still in the guard of a real DeepMimic clip: the feet
    # 29 cm apart fore and aft, placed 24 cm apart on the robot, whose back ankle this puts at
    # its dorsiflexion limit (the person's is bent further than the G1's range)
    stream = parse_bvh(standing_bvh(clip="punch"), unit="cm", up_axis="y")
    scene = motion_scene(h, stream_demonstrator(stream, "stand", "test"), HumanoidConfig())
    assert scene.feet.stagger > 0.2
    ankle = G1_JOINTS.index("r_leg_ankle_pitch_joint")
    assert scene.q0[ankle] == pytest.approx(h.lower[ankle], abs=2e-3)
    balanced, rollout = play(scene, balanced_references(scene)[0])
    assert not balanced.fell and balanced.zmp_inside_fraction == 1.0
    # both soles keep carrying the body: neither foot rocks off its sole
    loads = rollout.sole_forces[scene.start:].sum(axis=2)
    assert loads.min() > 0.2 * 9.81 * h.mass
