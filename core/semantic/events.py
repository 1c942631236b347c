"""Semantic event sequences, the phase mapping and the per-bin observations.

Notation (thesis 2.1.2, used the same way in ``psm``, ``kde_psm`` and ``subsequence``):

- ``events``: the semantic event sequence E(t) in {0, 1}, Eq. (1), sampled at T frames, shape (T,).
- ``phase``: phi in [0, 1], non-decreasing, phi = 0 at the first sample and 1 at the last,
  Eq. (2)-(5). Uniform time scaling by default, Eq. (3); the normalised arc length of a
  trajectory where one exists (2.2.1.2).
- ``n_states``: N_s, the number of phase bins Psi_i = [(i-1)/N_s, i/N_s), the last one closed,
  Eq. (7)-(8). States are 0-based in code: state ``i`` is the thesis's s_{i+1}.
- ``observations``: O_i = 1 when any event of the sequence falls in Psi_i, Eq. (9), shape (N_s,).

A sequence must have at least ``max(2, n_states)`` samples: two so that the phase is defined,
N_s so that every bin holds at least one sample under uniform time scaling (with T >= N_s,
sample k lies in bin floor(k N_s / (T - 1)), and every bin is hit). Shorter sequences are
rejected, never padded.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter, ShapeMismatch

__all__ = [
    "PHASES",
    "EventSequence",
    "arc_length_phase",
    "check_events",
    "check_n_states",
    "check_phase",
    "min_sequence_length",
    "observations",
    "sequence_phase",
    "state_index",
    "uniform_phase",
    "uniform_state_index",
]


def check_n_states(n_states: int) -> int:
    """Return ``n_states`` as an int after checking that it is an integer >= 1.

    Raises:
        InvalidParameter: if ``n_states`` is not an integer or is below 1.
    """
    if isinstance(n_states, bool) or not isinstance(n_states, int | np.integer):
        raise InvalidParameter(f"n_states must be an integer >= 1, got {n_states!r}")
    if n_states < 1:
        raise InvalidParameter(f"n_states must be >= 1, got {n_states}")
    return int(n_states)


def min_sequence_length(n_states: int) -> int:
    """The fewest samples a sequence needs for a model with ``n_states`` bins: max(2, N_s)."""
    return max(2, check_n_states(n_states))


def check_events(events: ArrayLike, n_states: int | None = None) -> NDArray[np.uint8]:
    """Validate a semantic event sequence E(t), Eq. (1), and return it as uint8 of shape (T,).

    Args:
        events: (T,) values in {0, 1} (bool or integer or float 0.0/1.0).
        n_states: when given, the sequence must have at least max(2, n_states) samples.

    Raises:
        ShapeMismatch: if ``events`` is not one-dimensional.
        InvalidData: if a value is not 0 or 1, or the sequence is too short.
    """
    arr = np.asarray(events)
    if arr.ndim != 1:
        raise ShapeMismatch(f"events must have shape (T,), got shape {arr.shape}")
    if arr.dtype.kind not in "biuf":
        raise InvalidData(f"events must be numeric 0/1, got dtype {arr.dtype}")
    bad = (arr != 0) & (arr != 1)
    if np.any(bad):
        first = int(np.flatnonzero(bad)[0])
        raise InvalidData(
            f"events must be 0 or 1, got {arr[first]!r} at sample {first}"
        )
    need = 2 if n_states is None else min_sequence_length(n_states)
    if arr.shape[0] < need:
        raise InvalidData(
            f"event sequence has {arr.shape[0]} samples; at least {need} are needed"
            + ("" if n_states is None else f" for n_states={n_states}")
        )
    return arr.astype(np.uint8)


def check_phase(phase: ArrayLike, n_samples: int) -> NDArray[np.float64]:
    """Validate a phase phi, Eq. (2)-(5): shape (T,), finite, non-decreasing, from 0 to 1.

    Raises:
        ShapeMismatch: if the shape is not (n_samples,).
        InvalidData: if a value is not finite, the phase decreases, or it does not start at 0
            and end at 1 (to 1e-12).
    """
    phi = np.asarray(phase, dtype=np.float64)
    if phi.shape != (n_samples,):
        raise ShapeMismatch(f"phase must have shape ({n_samples},), got {phi.shape}")
    if not np.all(np.isfinite(phi)):
        raise InvalidData("phase must be finite")
    if np.any(np.diff(phi) < 0):
        k = int(np.flatnonzero(np.diff(phi) < 0)[0])
        raise InvalidData(f"phase must be non-decreasing, it drops after sample {k}")
    if abs(phi[0]) > 1e-12 or abs(phi[-1] - 1.0) > 1e-12:
        raise InvalidData(f"phase must run from 0 to 1, got {phi[0]!r} .. {phi[-1]!r}")
    return phi


def uniform_phase(n_samples: int) -> NDArray[np.float64]:
    """Uniform time scaling phi_k = (t_k - t_0) / (t_end - t_0) = k / (T - 1), Eq. (3).

    The frame rate cancels, so only the sample count matters.

    Args:
        n_samples: T >= 2.

    Returns:
        (T,) phase in [0, 1].
    """
    if n_samples < 2:
        raise InvalidData(f"a phase needs at least 2 samples, got {n_samples}")
    return np.arange(n_samples, dtype=np.float64) / (n_samples - 1)


def arc_length_phase(position: ArrayLike) -> NDArray[np.float64]:
    """Phase from a trajectory's normalised arc length sigma = s(t) / s(t_T) (2.2.1.2).

    The arc length is that of the polyline through the samples (sum of chord lengths), so the
    phase stands still while the hand rests.

    Args:
        position: (T, D) positions [m], T >= 2.

    Returns:
        (T,) phase, non-decreasing from 0 to 1.

    Raises:
        ShapeMismatch: if ``position`` is not (T, D).
        InvalidData: if it holds NaN/inf, has fewer than 2 samples, or never moves.
    """
    y = np.asarray(position, dtype=np.float64)
    if y.ndim != 2:
        raise ShapeMismatch(f"position must have shape (T, D), got {y.shape}")
    if y.shape[0] < 2 or not np.all(np.isfinite(y)):
        raise InvalidData(f"position must be finite with at least 2 samples, got {y.shape}")
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(y, axis=0), axis=1))])
    if s[-1] <= 0.0:
        raise InvalidData("the trajectory never moves: its arc length is 0, no phase exists")
    phi = s / s[-1]
    phi[-1] = 1.0
    return phi


PHASES = ("uniform", "arc_length")
"""The phase mappings a PSM is trained and scored with: uniform time scaling, Eq. (3), or the
normalised arc length of the hand's path over the sequence (2.1.2.1.1, 2.2.1.2)."""


def sequence_phase(mapping: str, n_samples: int, path: ArrayLike | None
                   ) -> NDArray[np.float64] | None:
    """The phase of a sequence of T samples under a phase mapping of :data:`PHASES`.

    Args:
        mapping: ``"uniform"`` or ``"arc_length"``.
        n_samples: T.
        path: (T, D) hand positions [m] at the sequence's samples; read by ``"arc_length"``
            only, which refuses to go without it.

    Returns:
        None for ``"uniform"`` (the exact integer bins of Eq. (3), :func:`uniform_state_index`),
        else the (T,) :func:`arc_length_phase` of the path.

    Raises:
        InvalidParameter: an unknown mapping.
        InvalidData: ``"arc_length"`` without a path, or with a path that never moves.
        ShapeMismatch: a path of another length than T.
    """
    if mapping not in PHASES:
        raise InvalidParameter(f"phase must be one of {list(PHASES)}, got {mapping!r}")
    if mapping == "uniform":
        return None
    if path is None:
        raise InvalidData("this PSM's phase is the arc length of the hand's path (2.2.1.2): "
                          "scoring a sequence needs its hand path, none was given")
    y = np.asarray(path, dtype=np.float64)
    if y.ndim != 2 or y.shape[0] != n_samples:
        raise ShapeMismatch(f"the hand path must have shape ({n_samples}, D), got {y.shape}")
    return arc_length_phase(y)


def uniform_state_index(n_samples: int, n_states: int) -> NDArray[np.int64]:
    """State (bin) of every sample under uniform phase, Eq. (3), (7)-(8), in exact integers.

    Sample k has phi = k / (T - 1) and lies in bin floor(k N_s / (T - 1)), the last sample in
    the last bin. Integer arithmetic avoids rounding at bin edges.

    Returns:
        (T,) bin indices in 0 .. N_s - 1.
    """
    n_states = check_n_states(n_states)
    if n_samples < 2:
        raise InvalidData(f"a phase needs at least 2 samples, got {n_samples}")
    k = np.arange(n_samples, dtype=np.int64)
    return np.minimum(k * n_states // (n_samples - 1), n_states - 1)


def state_index(phase: NDArray[np.float64], n_states: int) -> NDArray[np.int64]:
    """Bin of each phase value: i with phi in Psi_i, Eq. (7)-(8) (phi = 1 goes to the last bin).

    Args:
        phase: (T,) phase in [0, 1] (see :func:`check_phase`).
        n_states: N_s.

    Returns:
        (T,) bin indices in 0 .. N_s - 1.
    """
    n_states = check_n_states(n_states)
    return np.minimum(np.floor(phase * n_states).astype(np.int64), n_states - 1)


def observations(
    events: ArrayLike, n_states: int, phase: ArrayLike | None = None
) -> NDArray[np.uint8]:
    """Per-bin observation O_i = 1 if any event falls in Psi_i, else 0, Eq. (9).

    Args:
        events: (T,) event sequence in {0, 1}, T >= max(2, N_s).
        n_states: N_s >= 1.
        phase: optional (T,) phase; uniform time scaling, Eq. (3), when omitted.

    Returns:
        (N_s,) observations in {0, 1}.

    Raises:
        InvalidData, ShapeMismatch, InvalidParameter: on bad events, phase or n_states.
    """
    e = check_events(events, n_states)
    if phase is None:
        idx = uniform_state_index(e.shape[0], n_states)
    else:
        idx = state_index(check_phase(phase, e.shape[0]), n_states)
    out = np.zeros(n_states, dtype=np.uint8)
    out[idx[e == 1]] = 1
    return out


@dataclass(frozen=True)
class EventSequence:
    """A semantic event sequence E(t) with its frame rate, Eq. (1).

    Attributes:
        events: (T,) uint8 in {0, 1}.
        fps: frame rate [Hz], > 0.
    """

    events: NDArray[np.uint8]
    fps: float

    def __post_init__(self) -> None:
        """Check the events and the frame rate."""
        object.__setattr__(self, "events", check_events(self.events))
        if not np.isfinite(self.fps) or self.fps <= 0:
            raise InvalidParameter(f"fps must be a positive finite number, got {self.fps!r}")

    @property
    def n_samples(self) -> int:
        """T, the number of samples."""
        return int(self.events.shape[0])

    @property
    def times(self) -> NDArray[np.float64]:
        """(T,) sample times [s] from 0."""
        return np.arange(self.n_samples, dtype=np.float64) / self.fps

    @property
    def event_times(self) -> NDArray[np.float64]:
        """Times [s] of the samples where E(t) = 1."""
        return self.times[self.events == 1]

    def phase(self) -> NDArray[np.float64]:
        """(T,) uniform phase, Eq. (3)."""
        return uniform_phase(self.n_samples)

    def observations(self, n_states: int, phase: ArrayLike | None = None) -> NDArray[np.uint8]:
        """(N_s,) per-bin observations O_i, Eq. (9); see :func:`observations`."""
        return observations(self.events, n_states, phase)
