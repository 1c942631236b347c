from __future__ import annotations

import numpy as np
import pytest

from core.errors import RecordingFormatError
from core.motion import parse_bvh, read_bvh
from core.motion.joint_maps import JointMap

TWO_JOINTS = """HIERARCHY
ROOT Hips
{
  OFFSET 0.0 0.0 0.0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT LeftUpLeg
  {
    OFFSET 10.0 -5.0 2.0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0.0 -40.0 0.0
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.008333333
0 90 0 0 0 0 0 0 0
5 85 -3 30 0 0 0 0 0
1 88 2 10 -20 45 60 -15 25"""

MAP = JointMap("two", ("Hips", "LeftUpLeg", "LeftUpLeg_end"),
               {"pelvis": ("Hips",), "l_hip": ("LeftUpLeg",), "l_knee": ("LeftUpLeg_end",)})


def _rx(a):
    c, s = np.cos(np.radians(a)), np.sin(np.radians(a))
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(np.radians(a)), np.sin(np.radians(a))
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a):
    c, s = np.cos(np.radians(a)), np.sin(np.radians(a))
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _reference(row):
    """The two-joint chain's forward kinematics, written out: root rotation Z X Y, the hip's
    X Y Z, each a product of the listed rotations in order; translations in cm, y up."""
    x, y, z, rz, rx, ry, hx, hy, hz = row
    root = _rz(rz) @ _rx(rx) @ _ry(ry)
    hips = np.array([x, y, z])
    hip = hips + root @ np.array([10.0, -5.0, 2.0])
    knee = hip + root @ _rx(hx) @ _ry(hy) @ _rz(hz) @ np.array([0.0, -40.0, 0.0])
    yup = np.array([hips, hip, knee]) / 100.0
    return np.stack([yup[:, 0], -yup[:, 2], yup[:, 1]], axis=1)  # y up -> z up: (x, -z, y)


def test_two_joints_read_to_their_forward_kinematics() -> None:
    s = parse_bvh(TWO_JOINTS, unit="cm", joints=MAP, required=())
    assert s.joints == ("pelvis", "l_hip", "l_knee")
    assert s.rate == pytest.approx(120.0, rel=1e-6) and s.orientations is None
    rows = [list(map(float, r.split())) for r in TWO_JOINTS.splitlines()[-3:]]
    for k, row in enumerate(rows):
        np.testing.assert_allclose(s.positions[k], _reference(row), atol=1e-12)


def test_units_and_up_axis_are_applied() -> None:
    cm = parse_bvh(TWO_JOINTS, unit="cm", joints=MAP, required=())
    inch = parse_bvh(TWO_JOINTS, unit="inch", joints=MAP, required=())
    np.testing.assert_allclose(inch.positions, cm.positions * 2.54, atol=1e-12)
    z = parse_bvh(TWO_JOINTS, unit="m", up_axis="z", joints=MAP, required=())
    np.testing.assert_allclose(z.positions[:, :, [0, 2]],
                               np.stack([cm.positions[..., 0], -cm.positions[..., 1]], -1) * 100,
                               atol=1e-9)


def test_a_file_from_disk_with_the_bvh_map(tmp_path) -> None:
    text = TWO_JOINTS.replace("LeftUpLeg", "mixamorig:LeftUpLeg")
    f = tmp_path / "a.bvh"
    f.write_text(text)
    s = read_bvh(f, unit="cm", required=())
    assert s.joints == ("pelvis", "l_hip")  # the end site is not in the bvh map
    with pytest.raises(RecordingFormatError, match="joint 'l_shoulder' is missing"):
        read_bvh(f, unit="cm")
    with pytest.raises(RecordingFormatError, match="exceeds the limit of 10"):
        read_bvh(f, unit="cm", max_bytes=10)


@pytest.mark.parametrize(("text", "words"), [
    ("hello", "not a BVH file"),
    (TWO_JOINTS.replace("Frames: 3", "Frames: 4"), "declares 4 frames, the file has 3"),
    (TWO_JOINTS.replace("5 85 -3", "5 nan -3"), "frame 1 has NaN or inf in joint 'Hips'"),
    (TWO_JOINTS.replace("5 85 -3", "5 x -3"), "not a number"),
    (TWO_JOINTS.replace(" 25", ""), "frame 2 has 8 values"),
    (TWO_JOINTS.replace("Frame Time: 0.008333333", "Frame Time: 0"), "Frame Time 0.0"),
    (TWO_JOINTS.replace("Frame Time: 0.008333333", "Frame Time: 0.0001"), "over 1000 Hz"),
    (TWO_JOINTS.replace("CHANNELS 3 Xrotation", "CHANNELS 3 Wrotation"), "Wrotation"),
    (TWO_JOINTS.replace("CHANNELS 3 X", "CHANNELS 4 X"), "CHANNELS must give their count"),
    (TWO_JOINTS.replace("ROOT Hips", "ROOT"), "a joint is declared as \\[.ROOT.\\]"),
])
def test_bad_files_are_refused_naming_the_problem(text, words) -> None:
    with pytest.raises(RecordingFormatError, match=words):
        parse_bvh(text, unit="cm", joints=MAP, required=())


def test_an_unknown_unit_is_refused() -> None:
    with pytest.raises(RecordingFormatError, match="length unit 'feet'"):
        parse_bvh(TWO_JOINTS, unit="feet", joints=MAP, required=())


def test_forward_kinematics_equals_scipy_euler_rotations_on_random_angles() -> None:
    """The rotation matrices built per axis equal scipy's intrinsic Euler rotations, joint by
    joint down a chain (an independent reference: scipy.spatial.transform)."""
    from scipy.spatial.transform import Rotation

    from core.motion.bvh import BvhJoint, bvh_positions

    rng = np.random.default_rng(11)
    orders = ["ZXY", "XYZ", "YZX"]
    hierarchy, first = [], 3
    hierarchy.append(BvhJoint("root", -1, np.zeros(3), ("Xposition", "Yposition", "Zposition",
                                                        *(f"{a}rotation" for a in orders[0])),
                              0, np.zeros((0, 3))))
    first = 6
    for k, order in enumerate(orders[1:] * 2, start=1):
        hierarchy.append(BvhJoint(f"j{k}", k - 1, rng.normal(size=3),
                                  tuple(f"{a}rotation" for a in order), first,
                                  np.zeros((0, 3))))
        first += 3
    values = rng.uniform(-180, 180, (50, first))
    _, got = bvh_positions(hierarchy, values)
    world = Rotation.from_euler(orders[0], values[:, 3:6], degrees=True)
    want = [values[:, :3]]
    for j in hierarchy[1:]:
        want.append(want[-1] + world.apply(j.offset))
        cols = [j.first + i for i in range(3)]
        world = world * Rotation.from_euler("".join(c[0] for c in j.channels),
                                            values[:, cols], degrees=True)
    np.testing.assert_allclose(got, np.stack(want, axis=1), atol=1e-9)
