"""Run budgets: the rollouts a config asks for, and the limits a running run is held to.

Every config field has bounds, but bounds multiply: via-point's largest series x iterations x
rollouts is 2e9 rollouts, a run no one can wait for. So the total number of rollouts a config
asks for is computed from the config itself, before the run is queued, and compared with
:attr:`RunBudget.max_rollouts`. What cannot be known in advance is enforced while the run
executes: the runner ends a run that passes :attr:`RunBudget.wall_s` or sends more than
:attr:`RunBudget.max_events` progress events, and its worker process may not grow its address
space by more than :attr:`RunBudget.memory_bytes` (``RLIMIT_AS``; an allocation past it fails,
and the run ends failed with the reason). A run past any budget ends as failed, naming the
budget, and frees its worker slot.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from core.errors import InvalidParameter

__all__ = ["RunBudget", "ROLLOUTS", "rollouts_of", "check_rollouts", "over_memory_message"]

Config = Mapping[str, Any]


@dataclass(frozen=True)
class RunBudget:
    """What one run may use.

    Attributes:
        wall_s: wall-clock time from its start [s].
        memory_bytes: address space its worker may add to what it had at the run's start
            [bytes] (``RLIMIT_AS``).
        max_events: progress events it may send.
        max_rollouts: rollouts its config may ask for.
    """

    wall_s: float = 3600.0
    memory_bytes: int = 4 * 1024**3
    max_events: int = 100_000
    max_rollouts: int = 1_000_000


def _via_point(c: Config) -> tuple[int, str]:
    s, m = c["series"], len(c["methods"])
    i, k = c["learner"]["iterations"], c["learner"]["rollouts_per_iteration"]
    return s * m * (i * (k + 1) + 1), (f"series {s} x methods {m} x (iterations {i} x "
                                       f"(rollouts_per_iteration {k} + 1 policy) + 1)")


def _liquid(c: Config) -> tuple[int, str]:
    t, i = c["trials"], c["learner"]["iterations"]
    return t * (i + 2), f"trials {t} x (iterations {i} + the initial and the final rollout)"


def _humanoid(c: Config) -> tuple[int, str]:
    m, i, k = len(c["motions"]), c["learner"]["iterations"], c["learner"]["rollouts"]
    return m * (i * (k + 1) + 3), (f"motions {m} x (iterations {i} x (rollouts {k} + 1 policy) "
                                   "+ 3 plays)")


ROLLOUTS: dict[str, Callable[[Config], tuple[int, str]]] = {
    "via-point": _via_point,
    "liquid": _liquid,
    "humanoid": _humanoid,
}
"""How many rollouts (simulated trials) each experiment's config asks for, at most, and the
product in words. Experiments without rollouts (kitchen: training and extraction) are absent:
the wall clock bounds them."""


def rollouts_of(experiment: str, config: Config) -> tuple[int, str] | None:
    """The rollouts a run's (complete, nested) config asks for, or None if it has none."""
    count = ROLLOUTS.get(experiment)
    return None if count is None else count(config)


def check_rollouts(experiment: str, config: Config, budget: RunBudget) -> None:
    """Refuse a config that asks for more rollouts than the budget.

    Raises:
        InvalidParameter: naming the count, how it is made and the budget.
    """
    found = rollouts_of(experiment, config)
    if found is not None and found[0] > budget.max_rollouts:
        raise InvalidParameter(
            f"the {experiment} config asks for {found[0]} rollouts ({found[1]}); a run may "
            f"have at most {budget.max_rollouts} (run_max_rollouts): lower the counts")


def over_memory_message(budget_bytes: int) -> str:
    """Why a run that ran out of its address space failed."""
    return (f"MemoryError: the run went over its memory budget (run_memory_bytes: "
            f"{budget_bytes / 2**20:.0f} MiB of address space beyond its worker's start)")
