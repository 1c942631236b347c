"""Configuration of the kitchen experiment: nested groups, bounds next to each field.

``KitchenConfig(seed, recordings_dir, train_fraction, tasks, psm, phmm, extraction, cv)``; built
from nested JSON or dotted keys (``phmm.n_states=6``) by :func:`core.config.make_config`.
"""

from __future__ import annotations

from dataclasses import dataclass

from core.config import check_config, nested, param
from core.errors import InvalidParameter
from core.io import KITCHEN_TASKS
from core.recognition import N_HYPOTHESES, SCORES, SELECTIONS
from core.semantic.events import PHASES

__all__ = ["KitchenConfig", "PsmConfig", "PhmmConfig", "ExtractionConfig", "CvConfig",
           "RECORDINGS_DIR_PATTERN", "MAX_DATA_WAIT_S"]

RECORDINGS_DIR_PATTERN = r"[\w ./+-]*"
"""Characters a recordings folder may be written with (letters, digits, ``_ ./+-``)."""
_MAX_PHMM_STATES = 50
MAX_DATA_WAIT_S = 3000.0
"""[s] the longest wait for the data set: a run's wall-clock budget is an hour."""
_MAX_COVAR_REG = 1.0  # [m^2] a regulariser of a metre squared blurs every kitchen path away


@dataclass(frozen=True)
class PsmConfig:
    """The PSM of every action (its events on the labelled segments).

    Attributes:
        n_states: N_s, the PSM's phase bins; unset: by the product's rule
            (:data:`core.semantic.psm.STATES_RULE`: 25 under arc length, 10 under uniform).
        phase: the phase mapping (:data:`core.semantic.events.PHASES`): ``"uniform"``
            (Eq. (3), the thesis's) or ``"arc_length"`` (the arc length of the hand's path
            over the segment, 2.1.2.1.1; the product's default for recordings with a path).
    """

    n_states: int | None = param(None, ge=1, le=100)
    phase: str = param("uniform", choices=PHASES)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class PhmmConfig:
    """The left-right PHMM of every action (the hand's path, theta = the object position).

    Attributes:
        n_states: S, the PHMM's states (when not cross-validated).
        em_iterations: most Baum-Welch iterations.
        covar_reg: covariance regulariser c [m^2] (when not cross-validated).
    """

    n_states: int = param(8, ge=1, le=_MAX_PHMM_STATES)
    em_iterations: int = param(30, ge=0, le=1000)
    covar_reg: float = param(1e-5, ge=0.0, le=_MAX_COVAR_REG)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class ExtractionConfig:
    """How an action is searched in a held-out recording (:func:`core.recognition.extract_action`).

    Attributes:
        n_hypotheses: windows the PSM passes to the PHMM (30 in the thesis).
        length_margin: searched lengths [(1 - m) min, (1 + m) max] of the training lengths.
        score: the length-fair PHMM score, one of ``core.recognition.SCORES``.
        selection: how hypotheses are chosen, one of ``core.recognition.SELECTIONS``.
        refine: hill-climb the winner over one-PSM-bin neighbourhoods.
        competitors: mix the task's other actions' PHMMs into each action's background.
    """

    n_hypotheses: int = param(N_HYPOTHESES, ge=1, le=1000)
    length_margin: float = param(0.25, ge=0.0, lt=1.0)
    score: str = param("background", choices=SCORES)
    selection: str = param("distinct", choices=SELECTIONS)
    refine: bool = True
    competitors: bool = True

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class CvConfig:
    """Cross-validation of S and c inside each task's training split.

    Attributes:
        folds: k of the k-fold cross-validation *inside each task's training split* that picks
            ``phmm.n_states`` and ``phmm.covar_reg`` from the grids below by the hierarchical
            accuracy on the held-out folds; 0 turns it off (``phmm``'s values are used).
        phmm_states: the grid of S.
        covar_reg: the grid of c [m^2].
    """

    folds: int = param(3, ge=0, le=20)
    phmm_states: tuple[int, ...] = param((4, 6, 8, 12), ge=1, le=_MAX_PHMM_STATES, max_items=10)
    covar_reg: tuple[float, ...] = param((1e-5, 1e-4), ge=0.0, le=_MAX_COVAR_REG, max_items=10)

    def __post_init__(self) -> None:
        check_config(self)
        if self.folds == 1:
            raise InvalidParameter("cv.folds must be 0 (off) or >= 2, got 1")
        if self.folds and (not self.phmm_states or not self.covar_reg):
            raise InvalidParameter("cross-validation (cv.folds >= 2) needs non-empty grids "
                                   "cv.phmm_states and cv.covar_reg")


@dataclass(frozen=True)
class KitchenConfig:
    """Configuration of the kitchen experiment (JSON-safe fields, all with defaults).

    Attributes:
        seed: the split of task k uses SeedSequence([seed, k]).
        recordings_dir: recordings folder; "" means the embedded default set (generated,
            cached). Letters, digits and ``_ ./+-`` only, at most 1024 characters.
        data_wait_s: how long [s] to wait for ``recordings_dir`` to hold the whole kitchen
            set while a builder writes it (the server's first-start build), reporting its
            progress; 0: read the folder as it is.
        train_fraction: share of each task's recordings used for training.
        tasks: which tasks to run, from ``core.io.KITCHEN_TASKS``.
        psm: the PSMs.
        phmm: the PHMMs.
        extraction: the search for each action in a held-out recording.
        cv: the cross-validation of the PHMMs' S and c.
    """

    seed: int = param(0, ge=0, le=2**31 - 1)
    recordings_dir: str = param("", pattern=RECORDINGS_DIR_PATTERN, max_length=1024)
    data_wait_s: float = param(0.0, ge=0.0, le=MAX_DATA_WAIT_S)
    train_fraction: float = param(0.75, gt=0.0, lt=1.0)
    tasks: tuple[str, ...] = param(KITCHEN_TASKS, choices=KITCHEN_TASKS, min_items=1,
                                   max_items=len(KITCHEN_TASKS))
    psm: PsmConfig = nested(PsmConfig)
    phmm: PhmmConfig = nested(PhmmConfig)
    extraction: ExtractionConfig = nested(ExtractionConfig)
    cv: CvConfig = nested(CvConfig)

    def __post_init__(self) -> None:
        check_config(self)
