"""Windows scored each at its own theta, estimated by the PHMM's EM (Wilson & Bobick 1999).

When the object position is not known, every hypothesis [s, e) gets the theta that maximises
its likelihood, theta_k = argmax p(X[s:e] | theta, lambda), found by
:func:`core.trajectory.phmm.estimate_theta` (EM on theta from the equal-split alignment and
from the training thetas' mean, the better of the two kept; over the paths that end in the
last state when the model is scored so; in the directions of theta the window does not inform
it stays at the training thetas' mean), and is scored at it: the
log-likelihood log p(X[s:e] | theta_k) (paths ending in the last state for a left-right
model, ``final_state``) and the same length-fair score (:mod:`core.recognition.scoring`) as
with a known theta, the background's competitors placed at theta_k too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from core.errors import InvalidParameter
from core.recognition.action_models import ActionModel
from core.recognition.scoring import SCORES
from core.trajectory.phmm import estimate_theta

__all__ = ["ThetaScores", "score_at_own_theta", "window_log_likelihood"]


@dataclass(frozen=True)
class ThetaScores:
    """K windows, each scored at its own estimated theta.

    Attributes:
        fair: (K,) the length-fair score [nats or nats / sample].
        log_likelihood: (K,) log p(X[s:e] | theta_k) [nats].
        thetas: (K, P) the estimates.
    """

    fair: NDArray[np.float64]
    log_likelihood: NDArray[np.float64]
    thetas: NDArray[np.float64]


def window_log_likelihood(model: ActionModel, window: NDArray[np.float64],
                          theta: NDArray[np.float64]) -> float:
    """The log-likelihood of one window (L, D) at theta, the final-state condition applied."""
    return model.phmm.log_likelihood(window, theta, model.final_state)


def score_at_own_theta(
    model: ActionModel,
    positions: NDArray[np.float64],
    starts: NDArray[np.int64],
    ends: NDArray[np.int64],
    score: str,
) -> ThetaScores:
    """Each window [starts[k], ends[k]) of ``positions`` (T, D) scored at its own theta.

    Raises:
        InvalidParameter: an unknown score, or a PHMM without theta (P = 0) or whose W
            carries no information on it.
    """
    if score not in SCORES:
        raise InvalidParameter(f"score={score!r} is unknown; allowed: {SCORES}")
    k = starts.shape[0]
    fair, lls = np.empty(k), np.empty(k)
    thetas = np.empty((k, model.phmm.n_params))
    center = model.thetas.mean(axis=0) if model.thetas.shape[0] else None
    seeds = None if center is None else center[None]
    for i, (s, e) in enumerate(zip(starts.tolist(), ends.tolist(), strict=True)):
        window = positions[s:e]
        if model.final_state and e - s < model.phmm.n_states:  # cannot reach the last state
            fair[i], lls[i], thetas[i] = -np.inf, -np.inf, center if center is not None else 0
            continue
        thetas[i] = estimate_theta(model.phmm, window, starts=seeds, center=center,
                                   final_state=model.final_state).theta
        lls[i] = window_log_likelihood(model, window, thetas[i])
        if score == "per_sample":
            fair[i] = lls[i] / (e - s)
        else:
            fair[i] = lls[i] - float(model.background_log_density(window, thetas[i]).sum())
    return ThetaScores(fair, lls, thetas)
