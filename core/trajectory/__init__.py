"""Movement primitives: DMP with temporal scaling nu(x), arc-length DMP, their basis.

Notation (used the same way in every module of this package; thesis Sec. 2.2.1):

- T samples, D degrees of freedom, N forcing basis functions, M speed basis functions,
  K rollouts (parameter sets integrated in one call).
- y (T, D) positions; t (T,) time [s]; g (D,) goal; y0 (D,) start; tau [s] duration.
- x phase in (0, 1]: x = exp(-alpha_x t / tau) for the plain DMP (22), exp(-alpha_x sigma) for
  the AL-DMP (36). z = tau dy/dt (DMP) or dy/dsigma (AL-DMP).
- w (D, N) forcing weights; f(x) = features(x) @ w.T with features = psi / sum psi * x, i.e.
  the normalised activations *including* the factor x (Eq. (19)). ``activations`` are the
  normalised psi *without* x.
- v (M,) speed weights: nu(x) = 1 + psi/sum psi @ v (29) for the DMP;
  sigma_dot(x) = 1 + (psi/sum psi @ v) x (45) for the AL-DMP.
- Batched inputs: weights (K, D, N), speed weights (K, M); outputs (K, T, D) on a common
  uniform time grid t_n = n dt (:class:`Rollout`), with the phase x (K, T), the progress
  (plain time s, or sigma) (K, T) and the duration per rollout (K,).
- For a fixed start, goal, tau and v, a rollout is affine in w: :class:`LinearRollout`
  gives Y = offset + matrix @ w.T with (T, N) matrices shared by all DOFs.
"""

from core.trajectory.aldmp import ALDMP, arc_length
from core.trajectory.basis import GaussianBasis
from core.trajectory.discretization import Gains, discretize, lti_scan
from core.trajectory.dmp import DMP
from core.trajectory.integration import DMPState, LinearRollout, Rollout
from core.trajectory.regression import fit_weights

__all__ = [
    "ALDMP",
    "DMP",
    "DMPState",
    "GaussianBasis",
    "Gains",
    "LinearRollout",
    "Rollout",
    "arc_length",
    "discretize",
    "fit_weights",
    "lti_scan",
]
