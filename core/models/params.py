"""The parameters of each model kind, with their bounds (:mod:`core.config`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from core.config import check_config, config_to_dict, make_config, param
from core.errors import InvalidParameter

__all__ = ["PsmParams", "PathParams", "PhmmParams", "PARAMS", "KINDS", "check_params"]


@dataclass(frozen=True)
class PsmParams:
    """Training a PSM (Eq. (6)-(14)).

    Attributes:
        n_states: N_s, phase bins; unset: by the phase (:func:`core.semantic.psm.default_n_states`:
            25 for arc length, at most the shortest segment, 10 for uniform).
        eps: clamp of B to [eps, 1 - eps].
        phase: the phase mapping, ``"uniform"`` (Eq. (3)) or ``"arc_length"`` (the normalised
            arc length of the hand's path over the segment, 2.2.1.2); unset: ``"arc_length"``
            when every training segment's recording has a hand trajectory, else ``"uniform"``
            (:func:`core.models.training.train_model` stores the outcome and the rule).
    """

    n_states: int | None = param(None, ge=1, le=1000)
    eps: float = param(0.01, gt=0.0, lt=0.5)
    phase: str | None = param(None, choices=("uniform", "arc_length"))

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class PathParams:
    """Fitting a DMP or an AL-DMP to one segment's hand path.

    Attributes:
        n_basis: basis functions per dimension.
        example: which of the action's segments (in the order given) is fitted.
    """

    n_basis: int = param(30, ge=2, le=1000)
    example: int = param(0, ge=0, le=100_000)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class PhmmParams:
    """Training a PHMM by Baum-Welch (Appendix A).

    Attributes:
        n_states: S, hidden states.
        n_iter: most EM iterations per start.
        covar_reg: covariance regulariser c [m^2].
        restarts: random alignments tried after the equal-split and segmentation starts
            (:func:`core.trajectory.phmm.train_phmm`); the best likelihood wins.
        seed: seeds the random alignments.
    """

    n_states: int = param(8, ge=1, le=100)
    n_iter: int = param(30, ge=1, le=1000)
    covar_reg: float = param(1e-5, ge=0.0, le=1.0)
    restarts: int = param(0, ge=0, le=50)
    seed: int = param(0, ge=0, le=2**31 - 1)

    def __post_init__(self) -> None:
        check_config(self)


PARAMS: dict[str, type] = {"psm": PsmParams, "dmp": PathParams, "aldmp": PathParams,
                           "phmm": PhmmParams}
KINDS: tuple[str, ...] = tuple(PARAMS)


def check_params(kind: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """The kind's parameters with ``params`` set over the defaults, as plain values.

    Raises:
        InvalidParameter: an unknown kind or parameter, a wrong type or a value out of bounds.
    """
    if kind not in PARAMS:
        raise InvalidParameter(f"model kind {kind!r} is unknown; use one of {KINDS}")
    return config_to_dict(make_config(PARAMS[kind], params))
