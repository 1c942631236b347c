"""Resampling a skeleton stream onto evenly spaced times at a given rate.

Body-part tracks (:class:`core.balance.tracks.SkeletonTracks`) need one rate; capture comes at
its own, sometimes uneven, times (DeepMimic frames carry their own durations). :func:`resample`
puts a stream on the times ``t_0 + k / rate`` that fit inside its span: positions are
interpolated linearly, orientations by spherical linear interpolation (slerp), per joint.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation, Slerp

from core.errors import InvalidParameter
from core.motion.skeleton import MAX_RATE_HZ, SkeletonStream

__all__ = ["resample", "is_uniform", "UNIFORM_TOLERANCE"]

UNIFORM_TOLERANCE = 1e-3
"""Largest relative deviation of a sample interval from the median that counts as even."""
_MAX_SAMPLES = 10_000_000


def is_uniform(stream: SkeletonStream, tolerance: float = UNIFORM_TOLERANCE) -> bool:
    """Whether every interval of ``stream.t`` is within ``tolerance`` (relative) of the median."""
    dt = np.diff(stream.t)
    return bool(np.all(np.abs(dt - np.median(dt)) <= tolerance * np.median(dt)))


def resample(stream: SkeletonStream, rate: float) -> SkeletonStream:
    """The stream at times ``t_0 + k / rate``, k = 0 .. floor((t_end - t_0) rate).

    Args:
        stream: the stream.
        rate: the new rate [Hz], in (0, :data:`MAX_RATE_HZ`].

    Returns:
        A stream with the same joints; positions (T', J, 3) interpolated linearly, orientations
        (T', J, 4) slerped (w, x, y, z), when the stream has them.

    Raises:
        InvalidParameter: a rate out of range, or one that would make fewer than 2 samples or
            more than 10 million.
    """
    if not (np.isfinite(rate) and 0 < rate <= MAX_RATE_HZ):
        raise InvalidParameter(f"rate {rate!r} Hz must be in (0, {MAX_RATE_HZ:.0f}]")
    span = float(stream.t[-1] - stream.t[0])
    n = int(np.floor(span * rate + 1e-9)) + 1
    if not 2 <= n <= _MAX_SAMPLES:
        raise InvalidParameter(f"rate {rate} Hz over {span:.3f} s gives {n} samples; "
                               f"2 to {_MAX_SAMPLES} allowed")
    t = stream.t[0] + np.arange(n) / rate
    t[-1] = min(t[-1], stream.t[-1])
    positions = _interpolate(stream.t, stream.positions, t)
    quats = None if stream.orientations is None else _slerp(stream.t, stream.orientations, t)
    return SkeletonStream(t, positions, stream.joints, quats)


def _interpolate(t: NDArray[np.float64], values: NDArray[np.float64],
                 at: NDArray[np.float64]) -> NDArray[np.float64]:
    """Linear interpolation of ``values`` (T, ...) from times ``t`` to ``at``."""
    k = np.clip(np.searchsorted(t, at, side="right") - 1, 0, len(t) - 2)
    w = ((at - t[k]) / (t[k + 1] - t[k])).reshape(-1, *([1] * (values.ndim - 1)))
    return (1.0 - w) * values[k] + w * values[k + 1]


def _slerp(t: NDArray[np.float64], quats: NDArray[np.float64],
           at: NDArray[np.float64]) -> NDArray[np.float64]:
    """Slerp of unit quaternions (T, J, 4) w, x, y, z from times ``t`` to ``at``, per joint."""
    out = np.empty((len(at), quats.shape[1], 4))
    for j in range(quats.shape[1]):
        slerp = Slerp(t, Rotation.from_quat(quats[:, j], scalar_first=True))
        out[:, j] = slerp(at).as_quat(scalar_first=True)
    return out
