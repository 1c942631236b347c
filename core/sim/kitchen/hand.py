"""The demonstrator's hand as the scripts hold it: grasp orientations, offsets, rotations.

Orientations are rotation matrices whose columns are the palm normal, the across-palm axis and
the fingers' direction, or quaternions w, x, y, z.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import NDArray

__all__ = ["FINGERTIP", "PALM", "R_SIDE", "R_TOP", "quat_of_matrix", "rot_y", "rot_z", "slerp"]

FINGERTIP = 0.1235 + 0.0008  # [m] hand origin above the top it touches (top grasp)
PALM = 0.011 + 0.0008  # [m] palm centre off the side it touches (side grasp)
R_SIDE = np.array([[-1.0, 0, 0], [0, 0, -1], [0, -1, 0]])  # palm to -x, fingers to the camera
R_TOP = np.array([[1.0, 0, 0], [0, -1, 0], [0, 0, -1]])  # fingers down


def quat_of_matrix(r: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrix (3, 3) to quaternion w, x, y, z."""
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(r, dtype=np.float64).ravel())
    return q


def rot_z(a: float) -> NDArray[np.float64]:
    """Rotation (3, 3) by ``a`` [rad] about z."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def rot_y(a: float) -> NDArray[np.float64]:
    """Rotation (3, 3) by ``a`` [rad] about y."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def slerp(q0: NDArray, q1: NDArray, s: float) -> NDArray[np.float64]:
    """Spherical interpolation from quaternion q0 (s = 0) to q1 (s = 1), the short way."""
    d = float(np.dot(q0, q1))
    if d < 0:
        q1, d = -q1, -d
    if d > 0.9995:
        q = q0 + s * (q1 - q0)
        return q / np.linalg.norm(q)
    th = math.acos(d)
    return (math.sin((1 - s) * th) * q0 + math.sin(s * th) * q1) / math.sin(th)
