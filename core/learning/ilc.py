"""Iterative learning control (thesis Sec. 3.2.1-3.2.2, Eqs. (68)-(72)).

Two updates of a signal from the error of the last repetition:

- :func:`ilc_update`, Eq. (68), on a time-indexed signal with a fixed number of samples:
  u(k, j + 1) = kappa (u(k, j) + eta e(k + lead, j)). The error is read ``lead`` samples ahead
  (``lead = 1`` in the thesis) to anticipate the effect of the action taken at k; the last
  ``lead`` samples read the last error sample (there is none further ahead).
- :func:`speed_ilc_update`, Eqs. (70)-(72), on the temporal scaling nu(x) of a DMP, indexed by
  the phase: nu(x_n, j + 1) = kappa (nu(x_n, j) + eta e(x_n + delta x_n, j)), with the phase
  step delta x_n = -(alpha_x nu_j(x_n) x_n / tau) delta_t (Eq. (71); Eq. (72) for an AL-DMP:
  the same with the arc-length step delta_s). The error is interpolated linearly in phase
  between the trial's samples and held constant beyond them.
"""

from __future__ import annotations

import numpy as np

from core.errors import InvalidData, InvalidParameter, ShapeMismatch

__all__ = ["ilc_update", "phase_step", "speed_ilc_update"]


def _check_gains(kappa: float, eta: float) -> None:
    if not np.isfinite(kappa) or not np.isfinite(eta):
        raise InvalidParameter(f"kappa and eta must be finite, got kappa={kappa}, eta={eta}")


def ilc_update(
    u: np.ndarray, e: np.ndarray, kappa: float = 1.0, eta: float = 0.4, lead: int = 1
) -> np.ndarray:
    """Eq. (68): u(k, j + 1) = kappa (u(k, j) + eta e(k + lead, j)).

    Args:
        u: (T, ...) control signal of repetition j (any trailing dimensions, e.g. (T, 2)).
        e: (T, ...) error of repetition j, same shape as ``u``.
        kappa: forgetting factor (1 keeps all of u).
        eta: learning gain.
        lead: how many samples ahead the error is read (>= 0; 1 in the thesis).

    Returns:
        (T, ...) the control signal of repetition j + 1.

    Raises:
        ShapeMismatch: if ``u`` and ``e`` differ in shape or are empty.
        InvalidParameter: if ``lead`` is negative or a gain is not finite.
    """
    u = np.asarray(u, dtype=float)
    e = np.asarray(e, dtype=float)
    if u.shape != e.shape or u.ndim == 0 or u.shape[0] == 0:
        raise ShapeMismatch(f"u and e must have the same shape (T, ...), got {u.shape}, {e.shape}")
    if lead < 0:
        raise InvalidParameter(f"lead must be >= 0 samples, got {lead}")
    _check_gains(kappa, eta)
    idx = np.minimum(np.arange(u.shape[0]) + lead, u.shape[0] - 1)
    return kappa * (u + eta * e[idx])


def phase_step(
    x: np.ndarray, nu: np.ndarray, alpha_x: float, tau: float, step: float
) -> np.ndarray:
    """Eqs. (71)-(72): delta x_n = -(alpha_x nu(x_n) x_n / tau) step.

    Args:
        x: (N,) phase samples x_n of the trial (dimensionless, in (0, 1]).
        nu: (N,) temporal scaling nu_j(x_n) at those samples.
        alpha_x: canonical system gain.
        tau: time constant [s] (1 for an AL-DMP, where ``step`` is an arc-length step).
        step: prediction step delta_t [s] (Eq. (71)) or delta_s (Eq. (72)).

    Returns:
        (N,) phase steps (<= 0 for positive nu: the phase decreases).
    """
    return -(alpha_x * np.asarray(nu, dtype=float) * np.asarray(x, dtype=float) / tau) * step


def speed_ilc_update(
    x: np.ndarray,
    nu: np.ndarray,
    e: np.ndarray,
    alpha_x: float,
    tau: float,
    step: float,
    kappa: float = 1.0,
    eta: float = 0.4,
) -> np.ndarray:
    """Eq. (70): nu(x_n, j + 1) = kappa (nu(x_n, j) + eta e(x_n + delta x_n, j)).

    Args:
        x: (N,) phase samples x_n of repetition j, strictly monotonic.
        nu: (N,) temporal scaling nu_j(x_n).
        e: (N,) error e(x_n, j), e.g. Eq. (69): xi_nu (nu_max - nu) - xi_d b.
        alpha_x: canonical system gain.
        tau: time constant [s] (1 for an AL-DMP).
        step: prediction step delta_t [s] or delta_s (see :func:`phase_step`).
        kappa: forgetting factor.
        eta: learning gain.

    Returns:
        (N,) the new temporal scaling nu_{j+1}(x_n) at the same phase samples.

    Raises:
        ShapeMismatch: if the three signals differ in length.
        InvalidData: if ``x`` is not strictly monotonic.
    """
    x, nu, e = (np.asarray(a, dtype=float) for a in (x, nu, e))
    if not (x.ndim == 1 and x.shape == nu.shape == e.shape and x.size >= 2):
        raise ShapeMismatch(
            f"x, nu, e must be (N,) with N >= 2, got {x.shape}, {nu.shape}, {e.shape}"
        )
    _check_gains(kappa, eta)
    dx = np.diff(x)
    if not (np.all(dx > 0) or np.all(dx < 0)):
        raise InvalidData("phase samples x must be strictly monotonic")
    order = np.argsort(x)
    e_ahead = np.interp(x + phase_step(x, nu, alpha_x, tau, step), x[order], e[order])
    return kappa * (nu + eta * e_ahead)
