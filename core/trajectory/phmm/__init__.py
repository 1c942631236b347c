"""Parametric hidden Markov models (Wilson & Bobick 1999; thesis Appendix A, Eq. (81)-(84)).

Notation (used the same way in :mod:`core.recognition`):

- S states, D observation dimensions, P parameter dimensions, T samples of one sequence.
- x_t (D,) an observation (here: the hand position on the frame clock [m]); X (T, D).
- theta (P,) the global parameter of a sequence (here: the object position [m]).
- State i emits N(x; mu_i(theta), Sigma_i) with mu_i(theta) = W_i theta + b_i, W (S, D, P),
  b (S, D), Sigma (S, D, D) full covariances. pi (S,) start, A (S, S) transitions, Eq. (84):
  lambda = {pi, A, B, W, b}. With W = 0 the model is a Gaussian HMM (Eq. (83)).
- Topology ``"left-right"``: pi = e_0, A[i, i] + A[i, i + 1] = 1, the last state absorbing
  (EM keeps the zeros of pi and A). ``"ergodic"``: all entries free.

Modules: :mod:`~core.trajectory.phmm.model` (the model, its checks, state posteriors and
sampling), :mod:`~core.trajectory.phmm.forward` (emissions and the forward-backward recursions
in log space, the references), :mod:`~core.trajectory.phmm.scaled` (the same recursions as a
few banded solves, the fast path), :mod:`~core.trajectory.phmm.alignment` (where EM starts),
:mod:`~core.trajectory.phmm.baum_welch` (training), :mod:`~core.trajectory.phmm.theta`
(estimating theta of a sequence), :mod:`~core.trajectory.phmm.synthetic` (random known PHMMs,
to check that training recovers them).
"""

from core.trajectory.phmm.alignment import START_KINDS, random_alignment, segment_alignment
from core.trajectory.phmm.baum_welch import (
    PHMMFit,
    SufficientStats,
    e_step,
    em,
    initial_phmm,
    m_step,
    penalty,
    train_phmm,
)
from core.trajectory.phmm.forward import (
    backward_log,
    forward_log,
    gaussian_log_emissions,
    is_bidiagonal,
)
from core.trajectory.phmm.model import (
    PHMM,
    TOPOLOGIES,
    check_sequences,
    posteriors,
    posteriors_log,
    sample_phmm,
)
from core.trajectory.phmm.scaled import scaled_forward, scaled_log_likelihood, scaled_posteriors
from core.trajectory.phmm.synthetic import random_phmm, training_set, w_correlation
from core.trajectory.phmm.theta import ThetaEstimate, estimate_theta

__all__ = [
    "TOPOLOGIES",
    "START_KINDS",
    "PHMM",
    "PHMMFit",
    "SufficientStats",
    "ThetaEstimate",
    "check_sequences",
    "gaussian_log_emissions",
    "forward_log",
    "is_bidiagonal",
    "backward_log",
    "posteriors",
    "posteriors_log",
    "scaled_forward",
    "scaled_log_likelihood",
    "scaled_posteriors",
    "initial_phmm",
    "em",
    "random_alignment",
    "segment_alignment",
    "e_step",
    "m_step",
    "penalty",
    "train_phmm",
    "estimate_theta",
    "sample_phmm",
    "random_phmm",
    "training_set",
    "w_correlation",
]
