"""A continuous PSM: kernel density estimate of event phases (the thesis's future work, 5).

The binned PSM, Eq. (6)-(16), asks per phase bin "was there an event?". The continuous model
drops the bins: the events of a sequence are a point pattern on the phase axis [0, 1], modelled
as an inhomogeneous Poisson process with intensity (events per unit phase)

    lambda(phi) = (1 / N_ex) sum_j K_h(phi; phi_j) + floor,

where phi_j are the phases of all events of the N_ex training sequences and K_h is a Gaussian
kernel of bandwidth h reflected at 0 and 1 (so mass does not leak past the ends). ``floor``
plays the role of eps: no phase is impossible. A sequence with events at psi_1 .. psi_n has
the Poisson log-likelihood

    L* = sum_l log lambda(psi_l) - integral_0^1 lambda(phi) dphi,

the continuous counterpart of Eq. (15); the integral is exact (normal CDFs). Every event sample
counts (the binned model counts a bin once however many events it holds).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import ndtr

from core.errors import InvalidData, InvalidParameter
from core.semantic.events import check_events, check_phase, uniform_phase

__all__ = ["DEFAULT_FLOOR", "KDEPSM", "event_phases", "train_kde_psm"]

DEFAULT_FLOOR = 0.1
"""Default intensity floor [events per unit phase]: our choice, one event per ten actions."""

_SCHEMA = "kde_psm/1"
_SQRT_2PI = np.sqrt(2.0 * np.pi)


def event_phases(events: ArrayLike, phase: ArrayLike | None = None) -> NDArray[np.float64]:
    """Phases of the samples where E = 1, Eq. (4)-(5).

    Args:
        events: (T,) event sequence in {0, 1}, T >= 2.
        phase: optional (T,) phase; uniform time scaling, Eq. (3), by default.

    Returns:
        (n,) event phases in [0, 1].
    """
    e = check_events(events)
    phi = uniform_phase(e.shape[0]) if phase is None else check_phase(phase, e.shape[0])
    return phi[e == 1]


def _check_positive(value: float, name: str, upper: float | None = None) -> float:
    ok = isinstance(value, int | float | np.floating) and not isinstance(value, bool)
    if not ok or not np.isfinite(value) or value <= 0 or (upper is not None and value > upper):
        limit = f"in (0, {upper}]" if upper is not None else "> 0"
        raise InvalidParameter(f"{name} must be a finite number {limit}, got {value!r}")
    return float(value)


def _images(centres: NDArray[np.float64]) -> NDArray[np.float64]:
    """Kernel centres with their reflections at 0 and 1, (3 M,)."""
    return np.concatenate([centres, -centres, 2.0 - centres])


@dataclass(frozen=True)
class KDEPSM:
    """A continuous PSM: KDE intensity of event phases (module docstring).

    Attributes:
        centres: (M,) phases of all training events, in [0, 1].
        n_examples: N_ex >= 1 training sequences.
        bandwidth: h, kernel standard deviation in phase units, 0 < h <= 1.
        floor: intensity floor [events per unit phase], > 0.
    """

    centres: NDArray[np.float64]
    n_examples: int
    bandwidth: float
    floor: float = DEFAULT_FLOOR

    def __post_init__(self) -> None:
        """Check the centres and parameters."""
        c = np.asarray(self.centres, dtype=np.float64)
        if c.ndim != 1 or not np.all(np.isfinite(c)) or np.any((c < 0) | (c > 1)):
            raise InvalidData("centres must be a 1-D array of phases in [0, 1]")
        if isinstance(self.n_examples, bool) or int(self.n_examples) < 1:
            raise InvalidData(f"n_examples must be >= 1, got {self.n_examples!r}")
        object.__setattr__(self, "centres", c)
        object.__setattr__(self, "n_examples", int(self.n_examples))
        object.__setattr__(self, "bandwidth", _check_positive(self.bandwidth, "bandwidth", 1.0))
        object.__setattr__(self, "floor", _check_positive(self.floor, "floor"))

    def intensity(self, phi: ArrayLike) -> NDArray[np.float64]:
        """lambda(phi) [events per unit phase] at (n,) phases in [0, 1]."""
        x = np.asarray(phi, dtype=np.float64)
        z = (x[..., None] - _images(self.centres)) / self.bandwidth
        dens = np.exp(-0.5 * z * z).sum(axis=-1) / (self.bandwidth * _SQRT_2PI)
        return dens / self.n_examples + self.floor

    def expected_count(self) -> float:
        """integral_0^1 lambda(phi) dphi: the expected number of events per sequence."""
        c = _images(self.centres)
        mass = ndtr((1.0 - c) / self.bandwidth) - ndtr(-c / self.bandwidth)
        return float(mass.sum()) / self.n_examples + self.floor

    def log_likelihood(self, events: ArrayLike, phase: ArrayLike | None = None,
                       path: ArrayLike | None = None) -> float:
        """Poisson log-likelihood L* of an event sequence (module docstring; cf. Eq. (15)).

        Args:
            events: (T,) event sequence in {0, 1}, T >= 2.
            phase: optional (T,) phase; uniform time scaling by default.
            path: not read (the KDE PSM has no phase mapping of its own; give ``phase``).
        """
        psi = event_phases(events, phase)
        return float(np.log(self.intensity(psi)).sum()) - self.expected_count()

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe description that :meth:`from_dict` reads back exactly."""
        return {
            "schema": _SCHEMA,
            "n_examples": self.n_examples,
            "bandwidth": self.bandwidth,
            "floor": self.floor,
            "centres": [float(c) for c in self.centres],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> KDEPSM:
        """Rebuild a model from :meth:`to_dict` output.

        Raises:
            InvalidData: on a wrong schema or missing or unknown keys.
        """
        keys = {"schema", "n_examples", "bandwidth", "floor", "centres"}
        if not isinstance(data, Mapping) or set(data) != keys:
            got = sorted(data) if isinstance(data, Mapping) else type(data).__name__
            raise InvalidData(f"a KDE PSM dict needs exactly the keys {sorted(keys)}, got {got}")
        if data["schema"] != _SCHEMA:
            raise InvalidData(f"KDE PSM schema must be {_SCHEMA!r}, got {data['schema']!r}")
        return cls(
            np.asarray(data["centres"], dtype=np.float64),
            data["n_examples"],
            data["bandwidth"],
            data["floor"],
        )


def train_kde_psm(
    sequences: Sequence[ArrayLike],
    bandwidth: float,
    floor: float = DEFAULT_FLOOR,
    phases: Sequence[ArrayLike] | None = None,
) -> KDEPSM:
    """Train a continuous PSM from N_ex event sequences.

    Args:
        sequences: N_ex >= 1 event sequences, (T_n,) each in {0, 1}, T_n >= 2.
        bandwidth: kernel width h in phase units, 0 < h <= 1.
        floor: intensity floor [events per unit phase], > 0.
        phases: optional phase per sequence; uniform time scaling by default.

    Raises:
        InvalidData: on an empty training set or a bad sequence; InvalidParameter on h, floor.
    """
    if len(sequences) == 0:
        raise InvalidData("the training set is empty: at least one sequence is needed")
    if phases is not None and len(phases) != len(sequences):
        raise InvalidData(f"{len(phases)} phases given for {len(sequences)} sequences")
    centres = [
        event_phases(s, None if phases is None else phases[n]) for n, s in enumerate(sequences)
    ]
    return KDEPSM(np.concatenate(centres), len(sequences), bandwidth, floor)
