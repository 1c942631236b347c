"""The transformation system as an LTI system and its exact first-order-hold discretisation.

In a progress variable p (the plain time s for the DMP, the normalised arc length sigma for
the AL-DMP) with time constant tau_p (tau, or 1), Eq. (17)-(18), (33)-(35):

    tau_p z_p = alpha_z (beta_z (g - y) - z) + f(x),   tau_p y_p = z,   x = exp(-alpha_x p / tau_p)

is linear and time invariant in u = y - g and z, driven by f(x(p)). Over a step h it is
discretised exactly with a first-order hold on f (matrix exponential of the augmented system,
:func:`discretize`) and run as a linear recurrence by a log-depth doubling scan
(:func:`lti_scan`), vectorised across rollouts and DOFs. The only integration error is the
hold: f(x(p)) is replaced by its piecewise-linear interpolant between grid nodes, an O(h^2)
error in f, second order overall (tests check it against DOP853).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.linalg import expm

from core.errors import InvalidData
from core.trajectory.checks import check_positive

__all__ = [
    "Gains",
    "discretize",
    "gains_from_dict",
    "lti_scan",
    "node_responses",
    "system_matrix",
]


@dataclass(frozen=True)
class Gains:
    """Constants of the transformation and canonical systems, Eq. (17), (21).

    Attributes:
        alpha_z: spring-damper gain alpha_z > 0 [-].
        beta_z: stiffness ratio beta_z > 0 [-]; alpha_z / 4 is critical damping.
        alpha_x: phase decay alpha_x > 0 [-]; x = exp(-alpha_x) at the end of the movement.
    """

    alpha_z: float = 25.0
    beta_z: float = 6.25
    alpha_x: float = float(np.log(100.0))

    def __post_init__(self) -> None:
        for name in ("alpha_z", "beta_z", "alpha_x"):
            check_positive(name, getattr(self, name))


def gains_from_dict(data: dict[str, Any]) -> Gains:
    """Gains from their dict form."""
    if set(data) != {"alpha_z", "beta_z", "alpha_x"}:
        raise InvalidData(f"gains dict needs alpha_z, beta_z, alpha_x; got {sorted(data)}")
    return Gains(float(data["alpha_z"]), float(data["beta_z"]), float(data["alpha_x"]))


def system_matrix(gains: Gains, tau_p: float) -> np.ndarray:
    """(2, 2) matrix A of d/dp [u, z] = A [u, z] + [0, 1/tau_p] f, u = y - g, Eq. (17)-(18)."""
    return np.array([[0.0, 1.0], [-gains.alpha_z * gains.beta_z, -gains.alpha_z]]) / tau_p


def discretize(gains: Gains, tau_p: float, h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Exact first-order-hold discretisation over a step h.

    s_{n+1} = Phi s_n + G0 f_n + G1 f_{n+1} is exact when f is linear over the step.

    Args:
        gains: system constants.
        tau_p: time constant of the progress variable (tau, or 1 for the AL-DMP).
        h: step in the progress variable.

    Returns:
        Phi (2, 2), G0 (2,), G1 (2,).
    """
    m = np.zeros((4, 4))
    m[:2, :2] = system_matrix(gains, tau_p) * h
    m[1, 2] = h / tau_p
    m[2, 3] = 1.0
    e = expm(m)
    g1 = e[:2, 3]
    return e[:2, :2], e[:2, 2] - g1, g1


def lti_scan(phi: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Solve s_0 = e_0, s_n = Phi s_{n-1} + e_n by a doubling (Hillis-Steele) scan.

    Args:
        phi: (2, 2) transition matrix.
        e: (2, J, C) inputs for C independent columns.

    Returns:
        (2, J, C) states; equal to the sequential recurrence up to round-off.
    """
    s = e.copy()
    flat = s.reshape(2, -1)  # node j, column c at j * C + c: a shift by k nodes is k * C
    c = s.shape[2]
    p = phi.copy()
    k = 1
    while k < s.shape[1]:
        flat[:, k * c:] += p @ flat[:, :-k * c]  # the product is formed before the update
        p = p @ p
        k *= 2
    return s


def node_responses(gains: Gains, tau_p: float, h: float, feats: np.ndarray) -> np.ndarray:
    """Responses on a uniform p-grid to the initial state and to each feature column.

    Args:
        gains: system constants.
        tau_p: progress time constant.
        h: grid step.
        feats: (J, N) features at the nodes.

    Returns:
        (2, J, 2 + N): columns 0, 1 are the responses to u0 = 1 and z0 = 1; column 2 + i is
        the response to the forcing feats[:, i] from rest (rows: u, z).
    """
    phi, g0, g1 = discretize(gains, tau_p, h)
    j, n = feats.shape
    e = np.zeros((2, j, 2 + n))
    e[0, 0, 0] = 1.0
    e[1, 0, 1] = 1.0
    e[:, 1:, 2:] = g0[:, None, None] * feats[None, :-1] + g1[:, None, None] * feats[None, 1:]
    return lti_scan(phi, e)
