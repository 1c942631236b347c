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

from core.config import check_config, nested, param
from core.errors import InvalidData
from core.experiments.demonstration import Demonstration
from core.experiments.registry import ExperimentSpec
from core.io import Recording


@dataclass(frozen=True)
class Scale:
    """How the counted values are scaled.

    Attributes:
        factor: each value is multiplied by it.
    """

    factor: float = param(1.0, gt=0.0, le=10.0)

    def __post_init__(self) -> None:
        check_config(self)


@dataclass(frozen=True)
class CountConfig:
    """Count up.

    Attributes:
        steps: how many values.
        delay_s: wait after each [s].
        fail_at: raise at this step (-1: never).
        crash_at: kill the worker at this step (-1: never).
        seed: offset of the values.
        scale: a nested group.
        demonstration: a recording segment (this experiment needs its video).
        allocate_mb: memory to take (and touch) before counting [MiB].
    """

    steps: int = param(5, ge=0, le=100_000)
    delay_s: float = param(0.0, ge=0.0, le=10.0)
    fail_at: int = param(-1, ge=-1, le=100_000)
    crash_at: int = param(-1, ge=-1, le=100_000)
    seed: int = param(0, ge=0, le=1_000_000)
    scale: Scale = nested(Scale)
    demonstration: Demonstration = nested(Demonstration)
    allocate_mb: int = param(0, ge=0, le=100_000)  # last: the studio shows the first six

    def __post_init__(self) -> None:
        check_config(self)


def check_count_demonstration(config: CountConfig, recording: Recording) -> None:
    """Counting a demonstration needs its video (a stand-in for a real experiment's needs)."""
    if not recording.has_video:
        raise InvalidData(f"recording {recording.id!r} has no video: counting needs one")


@dataclass(frozen=True)
class CountResult:
    values: tuple[float, ...]

    def to_dict(self) -> dict:
        return {"values": list(self.values)}


def run_count(config: CountConfig,
              on_progress: Callable[[int, dict[str, float]], None] | None = None) -> CountResult:
    values = []
    held = bytearray(config.allocate_mb * 2**20)  # address space taken at once
    for step in range(config.steps):
        if step == config.fail_at:
            raise ValueError(f"planted failure at step {step}")
        if step == config.crash_at:
            os.kill(os.getpid(), signal.SIGKILL)
        value = config.scale.factor * float(config.seed * 100 + step) ** 0.5
        values.append(value)
        if on_progress is not None:
            on_progress(step, {"iteration": step, "cost_mean": value})
        time.sleep(config.delay_s)
    del held
    return CountResult(tuple(values))


def plot_count(result: CountResult, out_dir: Path) -> list[Path]:
    return []


COUNT = ExperimentSpec("count", __name__, "CountConfig", "run_count", "plot_count",
                       "count up, for tests", check="check_count_demonstration")
