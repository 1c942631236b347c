"""Tiny experiments that follow the registry contract, for the job-runner tests.

They run in real worker processes, exactly as the real experiments do; they only replace the
learning inside by counting, failing or crashing on purpose.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from core.experiments.registry import ExperimentSpec


@dataclass(frozen=True)
class CountConfig:
    steps: int = 5
    delay_s: float = 0.0
    fail_at: int = -1
    crash_at: int = -1
    seed: int = 0


@dataclass(frozen=True)
class CountResult:
    values: tuple[float, ...]

    def to_dict(self) -> dict:
        return {"values": list(self.values)}


def run_count(config: CountConfig,
              on_progress: Callable[[int, dict[str, float]], None] | None = None) -> CountResult:
    values = []
    for step in range(config.steps):
        if step == config.fail_at:
            raise ValueError(f"planted failure at step {step}")
        if step == config.crash_at:
            os.kill(os.getpid(), signal.SIGKILL)
        value = float(config.seed * 100 + step) ** 0.5
        values.append(value)
        if on_progress is not None:
            on_progress(step, {"iteration": step, "cost_mean": value})
        time.sleep(config.delay_s)
    return CountResult(tuple(values))


def plot_count(result: CountResult, out_dir: Path) -> list[Path]:
    return []


COUNT = ExperimentSpec("count", __name__, "CountConfig", "run_count", "plot_count",
                       "count up, for tests")
