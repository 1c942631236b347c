"""A recording's hand path on the frame clock, where events, labels and windows live.

Events and labels count frames at ``fps``; the trajectory has its own sample times ``t``
(typically 100 Hz). The PHMMs of the extraction are trained and used on the frame clock: the
path interpolated linearly at the frame times k / fps (DESIGN.md "Data", two clocks).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidData
from core.io import Recording

__all__ = ["CLOCK", "frame_positions", "object_theta"]

CLOCK = "frames"
"""The clock a PHMM body is trained on (stored in its body as ``clock``)."""


def frame_positions(rec: Recording, start: int = 0, end: int | None = None
                    ) -> NDArray[np.float64]:
    """The hand path at the frame times k / fps, start <= k < end, (end - start, D) [m].

    Raises:
        InvalidData: the recording has no trajectory.
    """
    if rec.t is None or rec.position is None:
        raise InvalidData(f"recording {rec.id!r} has no trajectory: this model needs one")
    stop = rec.frame_count if end is None else end
    times = np.arange(start, stop) / rec.fps
    return np.stack([np.interp(times, rec.t, rec.position[:, d])
                     for d in range(rec.position.shape[1])], axis=1)


def object_theta(rec: Recording, where: str) -> NDArray[np.float64]:
    """The recording's object position, the PHMM's theta (P,) [m].

    Raises:
        InvalidData: it has none (``where`` names the segment in the message).
    """
    if rec.object_position is None:
        raise InvalidData(f"recording {rec.id!r} has no object_position (the PHMM's theta) "
                          f"for segment {where}")
    return rec.object_position
