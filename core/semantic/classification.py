"""Classification of an event sequence by the highest L* over several models (2.1.2.2).

A model is anything with a ``log_likelihood(events, phase, path)`` (:class:`SemanticModel`): a
PSM, Eq. (15), scored with its own phase mapping (an arc-length PSM reads the hand path), or the
KDE PSM. A held-out threshold per model (:func:`unknown_threshold`) lets a
sequence that no model explains well be labelled "unknown".
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

from numpy.typing import ArrayLike

from core.errors import InvalidData, InvalidParameter
from core.semantic.psm import PSM, log_likelihood

__all__ = ["Classification", "SemanticModel", "classify", "unknown_threshold"]


def unknown_threshold(
    psm: PSM, held_out: Sequence[ArrayLike], phases: Sequence[ArrayLike] | None = None,
    paths: Sequence[ArrayLike] | None = None,
) -> float:
    """The "unknown" threshold: the lowest L* over held-out examples of the model (2.1.2.2).

    Args:
        psm: the model.
        held_out: examples of the model's action not used in training (at least one).
        phases: optional explicit phase per example.
        paths: (T_n, D) hand path per example, read by an arc-length PSM.

    Raises:
        InvalidData: if ``held_out`` is empty.
    """
    if len(held_out) == 0:
        raise InvalidData("the held-out set is empty: at least one example is needed")
    scores = [
        log_likelihood(psm, s, None if phases is None else phases[n],
                       None if paths is None else paths[n])
        for n, s in enumerate(held_out)
    ]
    return float(min(scores))


class SemanticModel(Protocol):
    """What :func:`classify` needs of a model: a log-likelihood of an event sequence."""

    def log_likelihood(self, events: ArrayLike, phase: ArrayLike | None = None,
                       path: ArrayLike | None = None) -> float:
        """Log-likelihood [nats] of a (T,) event sequence, optional (T,) phase, (T, D) path."""
        ...


@dataclass(frozen=True)
class Classification:
    """The outcome of :func:`classify`.

    Attributes:
        label: the winning model's name, or None for "unknown".
        log_likelihoods: L* under every model, by name.
    """

    label: str | None
    log_likelihoods: dict[str, float]


def classify(
    models: Mapping[str, SemanticModel],
    events: ArrayLike,
    thresholds: Mapping[str, float] | None = None,
    phase: ArrayLike | None = None,
    path: ArrayLike | None = None,
) -> Classification:
    """Classify an event sequence by the highest L* over several models (2.1.2.2).

    Models are PSMs, Eq. (15), or anything with the same ``log_likelihood`` (the KDE PSM).

    With ``thresholds``, models whose L* falls below their own threshold drop out; the label is
    the best of the rest, and None ("unknown") when every model drops out.

    Args:
        models: at least one named model (PSMs' N_s may differ).
        events: (T,) event sequence, T >= max(2, N_s) for every model.
        thresholds: optional per-model threshold (see :func:`unknown_threshold`); keys must be
            exactly the model names.
        phase: optional explicit (T,) phase, given to every model.
        path: (T, D) hand path [m]: each PSM takes its own phase mapping (an arc-length PSM
            needs the path when no explicit phase is given).

    Raises:
        InvalidParameter: if there are no models or the threshold keys differ from the names.
        InvalidData: an arc-length PSM and neither a phase nor a path.
    """
    if len(models) == 0:
        raise InvalidParameter("classify needs at least one model")
    if thresholds is not None and set(thresholds) != set(models):
        raise InvalidParameter(
            f"thresholds must name exactly the models {sorted(models)}, got {sorted(thresholds)}"
        )
    scores = {name: float(m.log_likelihood(events, phase, path)) for name, m in models.items()}
    passing = {
        n: s for n, s in scores.items() if thresholds is None or s >= thresholds[n]
    }
    label = max(passing, key=passing.__getitem__) if passing else None
    return Classification(label, scores)

