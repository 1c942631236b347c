from __future__ import annotations

from pathlib import Path

import numpy as np
import pybullet_data
import pytest
from scipy.spatial.transform import Rotation

from core.balance.skeleton import body_poses
from core.balance.tracks import PARTS
from core.errors import InvalidData
from core.motion import SkeletonStream, body_frames, read_deepmimic, resample
from core.motion.frames import BEND_FULL

FOREARM, SHANK, HEAD = 0.27, 0.42, 0.2  # [m] distal lengths added to body_poses' parts
JOINT_OF = {"pelvis": "pelvis", "torso": "spine", "head": "neck", "l_upper_arm": "l_shoulder",
            "r_upper_arm": "r_shoulder", "l_lower_arm": "l_elbow", "r_lower_arm": "r_elbow",
            "l_upper_leg": "l_hip", "r_upper_leg": "r_hip", "l_lower_leg": "l_knee",
            "r_lower_leg": "r_knee"}


def _joints(pos, mats):
    """Joint positions of one body of body_poses: parts sit at their proximal joints."""
    part = {p: (pos[i], mats[i]) for i, p in enumerate(PARTS)}
    j = {JOINT_OF[p]: part[p][0] for p in PARTS}
    j["head"] = part["head"][0] + part["head"][1] @ (0, 0, HEAD)
    for s in "lr":
        j[f"{s}_wrist"] = part[f"{s}_lower_arm"][0] + part[f"{s}_lower_arm"][1] @ (0, 0, -FOREARM)
        j[f"{s}_ankle"] = part[f"{s}_lower_leg"][0] + part[f"{s}_lower_leg"][1] @ (0, 0, -SHANK)
    return j


def _random_pose(rng, bend_min=np.radians(30)):
    """A body whose elbows and knees are hinges bent at least bend_min; any other rotation
    (the head turns without twist about its own axis: R_y R_x)."""
    rot = lambda: Rotation.random(random_state=rng)  # noqa: E731
    pose = {"torso": rot(), "head": Rotation.from_euler("YX", rng.uniform(-0.6, 0.6, 2))}
    for s in "lr":
        pose[f"{s}_upper_arm"] = rot()
        pose[f"{s}_lower_arm"] = Rotation.from_rotvec([0, -rng.uniform(bend_min, 2.4), 0])
        pose[f"{s}_upper_leg"] = rot()
        pose[f"{s}_lower_leg"] = Rotation.from_rotvec([0, rng.uniform(bend_min, 2.2), 0])
    return rot(), pose


def _stream(bodies, rate=60.0, noise=0.0, rng=None):
    joints = [_joints(*body_poses(*b)) for b in bodies]
    names = tuple(joints[0])
    pos = np.array([[j[n] for n in names] for j in joints])
    if noise:
        pos = pos + rng.normal(0, noise, pos.shape)
    truth = np.array([body_poses(*b)[1] for b in bodies])
    truth_pos = np.array([body_poses(*b)[0] for b in bodies])
    return SkeletonStream(np.arange(len(bodies)) / rate, pos, names), truth, truth_pos


def _angles(tracks, truth):
    out = {}
    for i, p in enumerate(PARTS):
        got = Rotation.from_quat(tracks.orientation[:, tracks.part(p)], scalar_first=True)
        out[p] = (got.inv() * Rotation.from_matrix(truth[:, i])).magnitude()
    return out


def test_frames_equal_the_true_frames_of_bodies_with_bent_hinges() -> None:
    rng = np.random.default_rng(0)
    stream, truth, truth_pos = _stream([_random_pose(rng) for _ in range(200)])
    tracks = body_frames(stream)
    assert tracks.fps == pytest.approx(60.0)
    for part, err in _angles(tracks, truth).items():
        assert err.max() < 1e-9, part
    np.testing.assert_allclose(tracks.position[:, : len(PARTS)], truth_pos, atol=1e-12)


def test_straight_limbs_get_the_untwisted_swing_of_their_parent() -> None:
    ident = Rotation.identity()
    bodies = [(ident, {p: ident for p in PARTS[1:]})]  # the calibration pose
    for a in (0.4, 1.2, -0.8):  # swings (turns about a horizontal axis), a yaw of the pelvis
        pose = {p: ident for p in PARTS[1:]}
        pose["l_upper_arm"] = Rotation.from_rotvec([a, 0, 0])
        pose["r_upper_arm"] = Rotation.from_rotvec([0.6 * a, 0.8 * a, 0])
        pose["l_upper_leg"] = Rotation.from_rotvec([0.3 * a, -0.4 * a, 0])
        bodies.append((Rotation.from_rotvec([0, 0, a]), pose))
    stream, truth, _ = _stream(bodies)
    tracks = body_frames(stream)
    np.testing.assert_allclose(tracks.orientation[0, :, 0], 1.0, atol=1e-12)  # the identity
    for part, err in _angles(tracks, truth).items():
        assert err.max() < 1e-9, part


def test_noisy_positions_give_frames_within_the_noise_bound() -> None:
    rng = np.random.default_rng(1)
    sigma = 0.002  # [m] per coordinate
    stream, truth, _ = _stream([_random_pose(rng) for _ in range(300)], noise=sigma, rng=rng)
    # a direction from two points ~FOREARM apart errs by ~sigma*sqrt(2)/FOREARM [rad]; the hinge
    # axis divides that by sin(bend) >= sin(30 deg); six such errors bound the worst sample
    bound = 6 * sigma * np.sqrt(2) / FOREARM / np.sin(np.radians(30))
    for part, err in _angles(body_frames(stream), truth).items():
        assert err.max() < bound, (part, err.max(), bound)


def test_deepmimic_orientations_and_positions_agree_where_positions_see_them() -> None:
    walk = read_deepmimic(Path(pybullet_data.getDataPath()) / "data/motions/humanoid3d_punch.txt")
    a = body_frames(walk, source="positions")
    b = body_frames(walk, source="orientations")
    qa = Rotation.from_quat(a.orientation.reshape(-1, 4), scalar_first=True)
    qb = Rotation.from_quat(b.orientation.reshape(-1, 4), scalar_first=True)
    err = (qa.inv() * qb).magnitude().reshape(a.frames, len(a.parts))
    for part in ("pelvis", "torso"):
        assert err[:, a.part(part)].max() < 1e-9
    for s, limb, joints in (("l", "arm", ("shoulder", "elbow", "wrist")),
                            ("r", "arm", ("shoulder", "elbow", "wrist")),
                            ("l", "leg", ("hip", "knee", "ankle")),
                            ("r", "leg", ("hip", "knee", "ankle"))):
        p0, p1, p2 = (walk.joint(f"{s}_{j}") for j in joints)
        u, v = p0 - p1, p1 - p2
        bend = np.linalg.norm(np.cross(u, v), axis=1) / np.linalg.norm(u, axis=1) / \
            np.linalg.norm(v, axis=1)
        bent = bend >= BEND_FULL
        assert bent.sum() > 5
        for part in (f"{s}_upper_{limb}", f"{s}_lower_{limb}"):
            assert err[bent, a.part(part)].max() < 1e-6, part
    assert body_frames(walk).orientation == pytest.approx(b.orientation)  # auto: orientations


def test_uneven_times_need_a_rate_and_then_keep_the_motion() -> None:
    roll = read_deepmimic(Path(pybullet_data.getDataPath()) / "data/motions/humanoid3d_roll.txt")
    with pytest.raises(InvalidData, match="uneven; give a rate"):
        body_frames(roll)
    tracks = body_frames(roll, rate=roll.rate)
    assert tracks.fps == pytest.approx(roll.rate)
    assert tracks.frames == int(np.floor((roll.t[-1] - roll.t[0]) * roll.rate + 1e-9)) + 1


def test_joints_at_one_point_are_named() -> None:
    rng = np.random.default_rng(2)
    stream, _, _ = _stream([_random_pose(rng) for _ in range(3)])
    pos = stream.positions.copy()
    i, j = stream.joints.index("l_elbow"), stream.joints.index("l_wrist")
    pos[2, j] = pos[2, i]
    with pytest.raises(InvalidData, match="l_lower_arm's direction is undefined at sample 2"):
        body_frames(SkeletonStream(stream.t, pos, stream.joints))


def test_resampling_is_exact_for_linear_paths_and_constant_turns() -> None:
    t = np.sort(np.concatenate([[0.0, 1.0], np.random.default_rng(3).uniform(0, 1, 40)]))
    v, w = np.array([0.3, -0.2, 0.1]), np.array([0.0, 0.5, 2.0])  # [m/s], [rad/s]
    pos = (t[:, None] * v)[:, None, :] + np.array([[0, 0, 1.0], [0, 0.2, 0.5]])
    q = Rotation.from_rotvec(t[:, None] * w).as_quat(scalar_first=True)
    stream = SkeletonStream(t, pos, ("l_hip", "r_hip"), np.stack([q, q], axis=1))
    out = resample(stream, 120.0)
    assert out.rate == pytest.approx(120.0) and out.frames == 121
    np.testing.assert_allclose(out.positions[:, 0], out.t[:, None] * v + [0, 0, 1.0], atol=1e-12)
    want = Rotation.from_rotvec(out.t[:, None] * w)
    got = Rotation.from_quat(out.orientations[:, 1], scalar_first=True)
    assert (want.inv() * got).magnitude().max() < 1e-9


def test_face_forward_undoes_a_turn_and_a_shift_of_the_whole_body() -> None:
    from core.motion import face_forward, heading

    walk = read_deepmimic(Path(pybullet_data.getDataPath()) / "data/motions/humanoid3d_walk.txt")
    base = face_forward(walk)
    assert abs(heading(base)) < 1e-12
    feet = 0.5 * (base.joint("l_ankle")[0] + base.joint("r_ankle")[0])
    np.testing.assert_allclose(feet[:2], 0.0, atol=1e-12)
    turn = Rotation.from_rotvec([0, 0, 2.5])
    moved = SkeletonStream(base.t, turn.apply(base.positions.reshape(-1, 3)).reshape(
        base.positions.shape) + [3.0, -1.0, 0.0], base.joints, (turn * Rotation.from_quat(
            base.orientations.reshape(-1, 4), scalar_first=True)).as_quat(
                scalar_first=True).reshape(base.orientations.shape))
    assert heading(moved) == pytest.approx(heading(base) + 2.5)
    back = face_forward(moved)
    np.testing.assert_allclose(back.positions, base.positions, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(back.orientations * base.orientations, -1)), 1.0)
    # the frames turn with the body: the pelvis faces +x at the start
    tracks = body_frames(back)
    x_axis = Rotation.from_quat(tracks.orientation[0, tracks.part("pelvis")],
                                scalar_first=True).apply([1.0, 0, 0])
    assert x_axis[0] > 0.9
