"""Policy search over a parameter array: PI2, PoWER, ILC and directed exploration (Algorithm 1).

Notation (thesis Sec. 3.2, INDEX.md "Directed exploration"):

- theta (D, M): policy parameters, D groups (e.g. joints) of M parameters sharing one basis.
- Psi (N, M): basis activations Psi(n) at the N steps of a trial.
- r (K, N + 1): per-step costs of K trials, r(1..N) intermediate, r(N + 1) terminal (last column);
  C = sum_n r(n) is a trial's total cost. PoWER takes non-negative rewards in the same layout.

Learners see only these arrays and a batched rollout function (:mod:`core.learning.protocols`),
never a DMP or a simulator; the ILC step of Algorithm 1 is a callback the task provides.
"""

from core.learning.directed import (
    PHASE_ILC,
    PHASE_KNOWLEDGE_BASE,
    PHASE_RANDOM,
    DirectedExplorationConfig,
    DirectedResult,
    IlcStep,
    directed_exploration,
    mean_switch_iteration,
    switch_iteration,
)
from core.learning.ilc import ilc_update, phase_step, speed_ilc_update
from core.learning.pi2 import PI2, cost_to_go, pi2_probabilities, pi2_update
from core.learning.power import PoWER, indicator_reward, power_update, reward_to_go
from core.learning.protocols import (
    PolicySearchProblem,
    Rollout,
    best_trials,
    check_costs,
    check_psi,
    check_theta,
    total_cost,
)

__all__ = [
    "PHASE_ILC",
    "PHASE_KNOWLEDGE_BASE",
    "PHASE_RANDOM",
    "DirectedExplorationConfig",
    "DirectedResult",
    "IlcStep",
    "directed_exploration",
    "mean_switch_iteration",
    "switch_iteration",
    "ilc_update",
    "phase_step",
    "speed_ilc_update",
    "PI2",
    "cost_to_go",
    "pi2_probabilities",
    "pi2_update",
    "PoWER",
    "indicator_reward",
    "power_update",
    "reward_to_go",
    "PolicySearchProblem",
    "Rollout",
    "best_trials",
    "check_costs",
    "check_psi",
    "check_theta",
    "total_cost",
]
