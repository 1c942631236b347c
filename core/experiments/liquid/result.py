"""What one run of the liquid-transfer experiment produced: curves, durations, spills, profiles."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from core.config import config_to_dict
from core.experiments.liquid.config import LiquidConfig
from core.learning import mean_switch_iteration, switch_iteration

__all__ = ["LiquidResult"]


@dataclass(frozen=True)
class LiquidResult:
    """Everything one run of the experiment produced (S trials, I iterations).

    Attributes:
        config: the configuration that ran.
        phase: (S, I) strategy per iteration (0 knowledge base, 1 ILC, 2 random).
        cost: (S, I) total cost C of each iteration's rollout.
        best_cost: (S, I) lowest C of any rollout so far.
        duration: (S, I) duration of each iteration's rollout [s].
        spilled: (S, I) whether it spilled.
        initial_duration: duration of the demonstration's profile theta_1 [s].
        initial_cost: its total cost.
        final_duration: (S,) duration of the learned policy [s].
        final_spilled: (S,) whether the learned policy spills.
        final_cost: (S,) its total cost.
        best_dry_duration: (S,) shortest rollout without a spill in each trial [s].
        policy_duration: (S,) duration of Algorithm 1's own last policy theta_{I+1} [s] (the
            handed-over one with ``handover="policy"``; otherwise simulated for the record,
            not a learning rollout).
        policy_spilled: (S,) whether that policy spills.
        rollouts: (S,) rollouts per trial (initial + iterations + final evaluation).
        profile_sigma: (P,) sigma at which profiles are sampled.
        profile_iterations: iterations whose rollout's profile is kept (0: theta_1).
        profiles: (S, len(profile_iterations), P) cup speed [m/s] of those rollouts.
        final_profile: (S, P) cup speed of the learned policy [m/s].
        final_theta: (S, 1, M) the learned policies.
        knowledge_base_durations: (5,) durations of the knowledge-base profiles [s].
        ik_error_max: largest IK position error along the path [m].
        demonstration: where the demonstration came from: {"source": "built-in"} or
            {"source": "recording", "recording", "duration_s", "samples", "first_sample",
            "last_sample", "scale", "offset"} (:class:`~.recorded.PlacedPath`).
        sim_steps: MuJoCo arm steps simulated (1 ms each; the slosh takes one per
            plant.arm_substeps).
        cancelled: True if ``should_stop`` ended the run early (whole trials are kept).
        wall_s: wall time [s].
    """

    config: LiquidConfig
    phase: np.ndarray
    cost: np.ndarray
    best_cost: np.ndarray
    duration: np.ndarray
    spilled: np.ndarray
    initial_duration: float
    initial_cost: float
    final_duration: np.ndarray
    final_spilled: np.ndarray
    final_cost: np.ndarray
    best_dry_duration: np.ndarray
    policy_duration: np.ndarray
    policy_spilled: np.ndarray
    rollouts: np.ndarray
    profile_sigma: np.ndarray
    profile_iterations: tuple[int, ...]
    profiles: np.ndarray
    final_profile: np.ndarray
    final_theta: np.ndarray
    knowledge_base_durations: np.ndarray
    ik_error_max: float
    demonstration: dict[str, Any]
    sim_steps: int
    cancelled: bool
    wall_s: float

    @property
    def switch_iteration(self) -> tuple[int | None, ...]:
        """(S,) first iteration (1-based) with random exploration per trial (None: never)."""
        return tuple(switch_iteration(p) for p in self.phase)

    def summary(self) -> dict[str, Any]:
        """Headline figures: learned duration, ratio to the demonstration, spills."""
        learned = float(np.mean(self.final_duration)) if self.final_duration.size else None
        return {
            "trials": int(self.final_duration.size),
            "demo_duration_s": self.initial_duration,
            "learned_duration_s": learned,
            "learned_duration_std_s": float(np.std(self.final_duration))
            if self.final_duration.size else None,
            "ratio": learned / self.initial_duration if learned is not None else None,
            "spilled_trials": int(np.sum(self.final_spilled)),
            "best_dry_duration_s": float(np.mean(self.best_dry_duration))
            if self.best_dry_duration.size else None,
            "handover": self.config.handover,
            "policy_duration_s": float(np.mean(self.policy_duration))
            if self.policy_duration.size else None,
            "policy_spilled_trials": int(np.sum(self.policy_spilled)),
            "rollouts": int(np.max(self.rollouts)) if self.rollouts.size else 0,
            "switch_iteration_mean": mean_switch_iteration(self.switch_iteration),
            "switched_trials": sum(s is not None for s in self.switch_iteration),
            "sim_steps": self.sim_steps,
            "wall_s": self.wall_s,
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (arrays as lists), with the Fig. 35 profiles per iteration."""
        return {
            "config": config_to_dict(self.config),
            "summary": self.summary(),
            "phase": self.phase.tolist(),
            "cost": self.cost.tolist(),
            "best_cost": self.best_cost.tolist(),
            "duration": self.duration.tolist(),
            "spilled": self.spilled.tolist(),
            "initial_duration": self.initial_duration,
            "initial_cost": self.initial_cost,
            "final_duration": self.final_duration.tolist(),
            "final_spilled": self.final_spilled.tolist(),
            "final_cost": self.final_cost.tolist(),
            "best_dry_duration": self.best_dry_duration.tolist(),
            "policy_duration": self.policy_duration.tolist(),
            "policy_spilled": self.policy_spilled.tolist(),
            "rollouts": self.rollouts.tolist(),
            "switch_iteration": list(self.switch_iteration),
            "profile_sigma": self.profile_sigma.tolist(),
            "profile_iterations": list(self.profile_iterations),
            "profiles": self.profiles.tolist(),
            "final_profile": self.final_profile.tolist(),
            "final_theta": self.final_theta.tolist(),
            "knowledge_base_durations": self.knowledge_base_durations.tolist(),
            "ik_error_max": self.ik_error_max,
            "demonstration": self.demonstration,
            "sim_steps": self.sim_steps,
            "cancelled": self.cancelled,
            "wall_s": self.wall_s,
        }
