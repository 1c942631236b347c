from __future__ import annotations

import numpy as np
import pytest

from core.errors import RecordingFormatError
from core.motion import JOINTS, REQUIRED_JOINTS, check_stream, z_up


def _parts(T: int = 5, joints=REQUIRED_JOINTS):
    t = np.arange(T) / 120.0
    pos = np.random.default_rng(0).normal(size=(T, len(joints), 3))
    return t, pos, list(joints)


def test_a_valid_stream_keeps_its_own_rate() -> None:
    t, pos, names = _parts()
    s = check_stream(t, pos, names)
    assert s.rate == pytest.approx(120.0) and s.frames == 5
    np.testing.assert_array_equal(s.joint("l_knee"), pos[:, names.index("l_knee")])


@pytest.mark.parametrize(("change", "words"), [
    (lambda t, p, n: (t, p, [x for x in n if x != "r_ankle"]), "joint 'r_ankle' is missing"),
    (lambda t, p, n: (t, p, ["hips" if x == "l_hip" else x for x in n]), "not canonical"),
    (lambda t, p, n: (t, np.where(np.arange(p.size).reshape(p.shape) == 7, np.nan, p), n),
     "NaN or inf at sample 0, joint 'l_wrist'"),
    (lambda t, p, n: (t[::-1].copy(), p, n), "t must increase"),
    (lambda t, p, n: (t / 100.0, p, n), "over 1000 Hz"),
])
def test_bad_streams_are_refused_naming_the_problem(change, words) -> None:
    t, pos, names = _parts()
    if "missing" in words:
        pos = pos[:, : len(names) - 1]
    with pytest.raises(RecordingFormatError, match=words):
        check_stream(*change(t, pos, names))


def test_orientations_are_checked_and_renormalised() -> None:
    t, pos, names = _parts()
    q = np.zeros((5, len(names), 4))
    q[..., 0] = 1.005
    s = check_stream(t, pos, names, q)
    np.testing.assert_allclose(np.linalg.norm(s.orientations, axis=-1), 1.0)
    q[2, 3] = (2.0, 0, 0, 0)
    with pytest.raises(RecordingFormatError, match="sample 2, joint 'r_shoulder'"):
        check_stream(t, pos, names, q)


def test_z_up_is_a_proper_rotation_taking_y_up_to_z_up() -> None:
    p = np.random.default_rng(1).normal(size=(10, 3))
    q = z_up(p, "y")
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), np.linalg.norm(p, axis=1))
    np.testing.assert_allclose(z_up([0.0, 1.0, 0.0], "y"), [0.0, 0.0, 1.0])
    a, b = p[0], p[1]
    np.testing.assert_allclose(np.cross(z_up(a, "y"), z_up(b, "y")), z_up(np.cross(a, b), "y"),
                               atol=1e-12)
    assert set(REQUIRED_JOINTS) <= set(JOINTS)
