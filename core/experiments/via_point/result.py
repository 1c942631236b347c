"""What one run of the via-point experiment produced: learning curves per method, a summary."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from core.config import config_to_dict
from core.errors import InvalidParameter
from core.experiments.via_point.config import ViaPointConfig
from core.learning import mean_switch_iteration, switch_iteration

__all__ = ["MethodCurves", "ViaPointResult", "rollouts_to_reach"]


@dataclass(frozen=True)
class MethodCurves:
    """Learning curves of one method over S series and I iterations.

    Attributes:
        method: "pi2" or "directed".
        policy_cost: (S, I) total cost of the policy after each update (no noise).
        trial_cost: (S, I) mean total cost of each iteration's trials.
        best_cost: (S, I) lowest total cost of any trial so far.
        phase: (S, I) strategy per iteration (1 ILC, 2 random).
        rollouts: (S, I) learning trials so far (the initial trial included).
        initial_cost: (S,) cost of theta_1.
        via_distance: (S,) tip distance from the via point at the via time after learning [m].
        final_theta: (S, n, M) learned weights.
    """

    method: str
    policy_cost: np.ndarray
    trial_cost: np.ndarray
    best_cost: np.ndarray
    phase: np.ndarray
    rollouts: np.ndarray
    initial_cost: np.ndarray
    via_distance: np.ndarray
    final_theta: np.ndarray

    @property
    def switch_iteration(self) -> tuple[int | None, ...]:
        """(S,) first iteration (1-based) with random exploration per series (None: never)."""
        return tuple(switch_iteration(p) for p in self.phase)

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (arrays as lists)."""
        return {
            "method": self.method,
            "policy_cost": self.policy_cost.tolist(),
            "trial_cost": self.trial_cost.tolist(),
            "best_cost": self.best_cost.tolist(),
            "phase": self.phase.tolist(),
            "rollouts": self.rollouts.tolist(),
            "initial_cost": self.initial_cost.tolist(),
            "via_distance": self.via_distance.tolist(),
            "switch_iteration": list(self.switch_iteration),
        }


def rollouts_to_reach(curves: MethodCurves, threshold: float) -> np.ndarray:
    """(S,) learning trials each series needed until its policy cost <= threshold (NaN: never)."""
    hit = curves.policy_cost <= threshold
    first = np.argmax(hit, axis=1)
    out = curves.rollouts[np.arange(len(first)), first].astype(float)
    out[~hit.any(axis=1)] = np.nan
    return out


@dataclass(frozen=True)
class ViaPointResult:
    """Everything one run of the experiment produced.

    Attributes:
        config: the configuration that ran.
        curves: per method (in ``config.methods`` order), the learning curves.
        t: (N,) sample times [s].
        q_before: (N, n) joint path of the initial policy theta_1 [rad].
        q_after: (N, n) joint path learned by the first series of the last method [rad].
        cancelled: True if ``should_stop`` ended the run early (only whole series are kept).
        wall_s: wall time [s].
        demonstration: where the first policy came from: {"source": "built-in"} or
            {"source": "recording", "recording", "duration_s", "samples", "first_sample",
            "scale", "offset"} (:class:`~.recorded.TipPath`).
    """

    config: ViaPointConfig
    curves: tuple[MethodCurves, ...]
    t: np.ndarray
    q_before: np.ndarray
    q_after: np.ndarray
    cancelled: bool
    wall_s: float
    demonstration: dict[str, Any] = field(default_factory=lambda: {"source": "built-in"})

    def method(self, name: str) -> MethodCurves:
        """The curves of method ``name``.

        Raises:
            InvalidParameter: if that method did not run.
        """
        for c in self.curves:
            if c.method == name:
                return c
        ran = [c.method for c in self.curves]
        raise InvalidParameter(f"method {name!r} did not run; ran {ran}")

    def summary(self) -> dict[str, Any]:
        """Final costs, switch iteration, via distance; threshold = 2 x PI2's final mean cost."""
        out: dict[str, Any] = {}
        names = [c.method for c in self.curves]
        threshold = None
        if "pi2" in names and self.method("pi2").policy_cost.size:
            threshold = 2.0 * float(np.mean(self.method("pi2").policy_cost[:, -1]))
        out["threshold"] = threshold
        for c in self.curves:
            final = c.policy_cost[:, -1] if c.policy_cost.size else np.array([np.nan])
            entry: dict[str, Any] = {
                "final_cost_mean": float(np.mean(final)),
                "final_cost_std": float(np.std(final)),
                "viapoint_distance_mm_mean": float(np.mean(c.via_distance) * 1e3),
                "viapoint_distance_mm_max": float(np.max(c.via_distance) * 1e3)
                if c.via_distance.size
                else None,
            }
            if threshold is not None:
                reach = rollouts_to_reach(c, threshold)
                entry["rollouts_to_threshold"] = _nanmean(reach)
                entry["series_reaching_threshold"] = int(np.sum(np.isfinite(reach)))
            if c.method == "directed":
                entry["switch_iteration_mean"] = mean_switch_iteration(c.switch_iteration)
                entry["switched_series"] = sum(s is not None for s in c.switch_iteration)
            out[c.method] = entry
        return out

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form: config, summary, curves, the before/after joint paths."""
        return {
            "config": config_to_dict(self.config),
            "summary": self.summary(),
            "curves": [c.to_dict() for c in self.curves],
            "t": self.t.tolist(),
            "q_before": self.q_before.tolist(),
            "q_after": self.q_after.tolist(),
            "cancelled": self.cancelled,
            "wall_s": self.wall_s,
            "demonstration": self.demonstration,
        }


def _nanmean(a: np.ndarray) -> float | None:
    return float(np.mean(a[np.isfinite(a)])) if np.any(np.isfinite(a)) else None
