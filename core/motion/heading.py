"""Turning a skeleton stream to face +x with its feet at the origin (one rigid motion).

Capture faces wherever the person faced the camera or the capture volume: a BVH with y up and
the person facing +z faces -y once turned z up, a Kinect's person faces the sensor. The
retargeter and the stance placement read the world frame x forward, y left, z up, so
:func:`face_forward` applies one rotation about z and one horizontal translation to the whole
stream: at the chosen sample the hips' left-right axis becomes +y (forward = left x up = +x) and
the ankles' middle comes to x = y = 0. Heights are kept; the motion is otherwise unchanged.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from core.errors import InvalidData
from core.motion.skeleton import SkeletonStream

__all__ = ["face_forward", "heading"]


def heading(stream: SkeletonStream, sample: int = 0) -> float:
    """The direction the person faces at ``sample``: the angle [rad] of forward from +x.

    Forward is the hips' left-right axis (right hip -> left hip) crossed with +z, in the
    ground plane.

    Raises:
        InvalidData: the hips are one above the other (no horizontal left-right axis).
    """
    left = stream.joint("l_hip")[sample] - stream.joint("r_hip")[sample]
    forward = np.cross(left, [0.0, 0.0, 1.0])
    if np.hypot(forward[0], forward[1]) < 1e-6:
        raise InvalidData(f"the hips are one above the other at sample {sample}: no heading")
    return float(np.arctan2(forward[1], forward[0]))


def face_forward(stream: SkeletonStream, sample: int = 0) -> SkeletonStream:
    """The stream turned about z to face +x at ``sample``, its ankles' middle at x = y = 0.

    Raises:
        InvalidData: as :func:`heading`, or a stream without both ankles.
    """
    turn = Rotation.from_rotvec([0.0, 0.0, -heading(stream, sample)])
    feet = 0.5 * (stream.joint("l_ankle")[sample] + stream.joint("r_ankle")[sample])
    shift = -turn.apply(feet) * np.array([1.0, 1.0, 0.0])
    positions = turn.apply(stream.positions.reshape(-1, 3)).reshape(stream.positions.shape)
    quats = None
    if stream.orientations is not None:
        q = Rotation.from_quat(stream.orientations.reshape(-1, 4), scalar_first=True)
        quats = (turn * q).as_quat(scalar_first=True).reshape(stream.orientations.shape)
    return SkeletonStream(stream.t, positions + shift, stream.joints, quats)
