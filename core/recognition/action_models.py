"""The models of one action: its PSM, its PHMM, the window lengths searched, the background g.

The background model g explains the samples outside a window (the ``"background"`` score of
:mod:`core.recognition.scoring`): one full Gaussian over all training frames of the task, mixed
with the states of the task's other actions' PHMMs (``competitors``) at the recording's theta.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from core.errors import InvalidData, InvalidParameter, ShapeMismatch
from core.numerics import logsumexp
from core.semantic.events import min_sequence_length
from core.semantic.psm import PSM, train_psm
from core.trajectory.phmm import PHMM, gaussian_log_emissions, train_phmm

__all__ = ["ActionModel", "Background", "length_bounds", "train_action_model"]


@dataclass(frozen=True)
class Background:
    """The background model g: one Gaussian over all training frames of a task.

    Attributes:
        mean: (D,) [m].
        covar: (D, D) [m^2], positive definite.
    """

    mean: NDArray[np.float64]
    covar: NDArray[np.float64]

    @classmethod
    def fit(cls, frames: ArrayLike, covar_reg: float = 1e-5) -> Background:
        """Mean and covariance (+ covar_reg I) of (N, D) frames, N >= 2.

        Raises:
            InvalidData: with fewer than two frames or NaN.
        """
        x = np.asarray(frames, dtype=np.float64)
        if x.ndim != 2 or x.shape[0] < 2 or not np.all(np.isfinite(x)):
            raise InvalidData(f"background frames must be finite (N >= 2, D), got {x.shape}")
        cov = np.cov(x, rowvar=False).reshape(x.shape[1], x.shape[1])
        return cls(x.mean(axis=0), cov + covar_reg * np.eye(x.shape[1]))

    def log_density(self, X: ArrayLike) -> NDArray[np.float64]:  # noqa: N803
        """Per-frame log g(x_t), (T,)."""
        x = np.asarray(X, dtype=np.float64)
        return gaussian_log_emissions(x, self.mean[None], self.covar[None])[:, 0]

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe dict."""
        return {"mean": self.mean.tolist(), "covar": self.covar.tolist()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Background:
        """Inverse of :meth:`to_dict`."""
        return cls(np.asarray(data["mean"], dtype=np.float64),
                   np.asarray(data["covar"], dtype=np.float64))


@dataclass(frozen=True)
class ActionModel:
    """The two models of one action and the window lengths searched.

    Attributes:
        name: the action.
        psm: its semantic model (events).
        phmm: its trajectory model (positions, theta = the object position).
        min_length: shortest window searched [samples].
        max_length: longest window searched [samples].
        background: the model g of samples outside the action (``"background"`` score).
        final_state: a left-right window must end in the PHMM's last state.
        competitors: PHMMs of the task's other actions, mixed into g (module docstring).
        thetas: (N, P) the thetas of the PHMM's training segments, where EM on an unknown
            theta may start (:mod:`core.recognition.own_theta`); (0, P) when unknown.
    """

    name: str
    psm: PSM
    phmm: PHMM
    min_length: int
    max_length: int
    background: Background
    final_state: bool = True
    competitors: tuple[PHMM, ...] = ()
    thetas: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 0)))

    def __post_init__(self) -> None:
        if self.thetas.size == 0:
            object.__setattr__(self, "thetas", np.zeros((0, self.phmm.n_params)))
        if self.thetas.ndim != 2 or self.thetas.shape[1] != self.phmm.n_params:
            raise ShapeMismatch(f"thetas must have shape (N, {self.phmm.n_params}), got "
                                f"{self.thetas.shape}")
        low = min_sequence_length(self.psm.n_states)
        if not low <= self.min_length <= self.max_length:
            raise InvalidParameter(
                f"need max(2, N_s) = {low} <= min_length = {self.min_length} <= "
                f"max_length = {self.max_length}"
            )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-safe dict."""
        return {"name": self.name, "psm": self.psm.to_dict(), "phmm": self.phmm.to_dict(),
                "min_length": self.min_length, "max_length": self.max_length,
                "background": self.background.to_dict(), "final_state": self.final_state,
                "competitors": [c.to_dict() for c in self.competitors],
                "thetas": self.thetas.tolist()}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> ActionModel:
        """Inverse of :meth:`to_dict`."""
        phmm = PHMM.from_dict(data["phmm"])
        thetas = np.asarray(data.get("thetas", []), dtype=np.float64).reshape(-1, phmm.n_params)
        return cls(str(data["name"]), PSM.from_dict(data["psm"]), phmm,
                   int(data["min_length"]), int(data["max_length"]),
                   Background.from_dict(data["background"]), bool(data["final_state"]),
                   tuple(PHMM.from_dict(c) for c in data.get("competitors", [])), thetas)

    def background_log_density(self, X: NDArray, theta: ArrayLike) -> NDArray[np.float64]:  # noqa: N803
        """Per-frame log g(x_t), (T,): the broad Gaussian mixed with the competitors' states.

        One batched emission call for the broad Gaussian and every competitor state.
        """
        others = self.competitors
        means = np.concatenate([self.background.mean[None]] + [c.means(theta) for c in others])
        covars = np.concatenate([self.background.covar[None]] + [c.covars for c in others])
        table = gaussian_log_emissions(np.asarray(X, dtype=np.float64), means, covars)
        return logsumexp(table, axis=1) - np.log(table.shape[1])


def length_bounds(lengths: Sequence[int], n_states: int, margin: float) -> tuple[int, int]:
    """The window lengths searched: [(1 - margin) min, (1 + margin) max] of ``lengths``.

    Never below max(2, N_s), the shortest window a PSM of N_s states can score.
    """
    low = min_sequence_length(n_states)
    lo = max(low, int(np.floor(min(lengths) * (1.0 - margin))))
    hi = max(lo, int(np.ceil(max(lengths) * (1.0 + margin))))
    return lo, hi


def train_action_model(
    name: str,
    events: Sequence[ArrayLike],
    positions: Sequence[ArrayLike],
    thetas: ArrayLike,
    background: Background,
    n_psm_states: int = 10,
    n_phmm_states: int = 8,
    length_margin: float = 0.25,
    psm_phase: str = "uniform",
    **phmm_options: Any,
) -> ActionModel:
    """Train an action's PSM and PHMM from its labelled training segments.

    Args:
        name: the action.
        events: N segments of events (T_n,).
        positions: the same N segments of hand positions (T_n, D), on the events' clock.
        thetas: (N, P) object position of each segment's recording.
        background: the task's background model (:meth:`Background.fit` on training frames).
        n_psm_states: N_s of the PSM.
        n_phmm_states: S of the left-right PHMM.
        length_margin: searched lengths are [(1 - m) min T_n, (1 + m) max T_n].
        psm_phase: the PSM's phase mapping (:data:`core.semantic.events.PHASES`); an
            arc-length PSM is phased by the segments' positions.
        **phmm_options: passed to :func:`core.trajectory.phmm.train_phmm` (n_iter, tol,
            covar_reg, w_ridge, topology, starts, restarts, rng).

    Raises:
        ShapeMismatch: if events and positions differ in count or length.
    """
    if len(events) != len(positions):
        raise ShapeMismatch(f"{len(events)} event segments but {len(positions)} position segments")
    lengths = [int(np.shape(e)[0]) for e in events]
    if lengths != [int(np.shape(x)[0]) for x in positions]:
        raise ShapeMismatch("each event segment must be as long as its position segment")
    if not 0.0 <= length_margin < 1.0:
        raise InvalidParameter(f"length_margin must lie in [0, 1), got {length_margin!r}")
    paths = list(positions) if psm_phase == "arc_length" else None
    psm = train_psm(list(events), n_psm_states, phase=psm_phase, paths=paths)
    phmm = train_phmm(list(positions), thetas, n_phmm_states, **phmm_options).model
    lo, hi = length_bounds(lengths, n_psm_states, length_margin)
    return ActionModel(name, psm, phmm, lo, hi, background, phmm.topology == "left-right",
                       thetas=np.asarray(thetas, dtype=np.float64).reshape(len(events), -1))
