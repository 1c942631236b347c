"""bench/liquid.py's limit search: restarts in lockstep are the restarts one by one."""

from __future__ import annotations

import importlib.util
import sys
from functools import partial
from pathlib import Path
from types import ModuleType

import numpy as np

from core.config import make_config
from core.experiments.liquid import LiquidConfig, LiquidTask, RolloutBatcher, run_lockstep

SMALL = {"plant.path_steps": 1000, "costs.cost_steps": 50, "costs.settle_steps": 10}


def _load_bench() -> ModuleType:
    """bench/liquid.py by path (it imports bench/protocol.py as a module beside it)."""
    bench = Path(__file__).resolve().parents[2] / "bench"
    sys.path.insert(0, str(bench))
    try:
        spec = importlib.util.spec_from_file_location("bench_liquid", bench / "liquid.py")
        assert spec is not None and spec.loader is not None
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(bench))
    return module


def test_lockstep_restarts_equal_the_restarts_alone():
    # two restarts (two generations of 16 each) share one batched plant in two threads; each
    # must draw its own samples (with cma's "seed" they share numpy's global RNG: this fails)
    bench = _load_bench()
    task = LiquidTask(make_config(LiquidConfig, SMALL))
    start = bench.limit_start(task)

    def run(seeds: list[int]) -> list[dict]:
        batcher = RolloutBatcher(task.simulate, len(seeds))
        return run_lockstep(batcher, [partial(bench._cma_restart, task, batcher, 17, s, start)
                                      for s in seeds])

    both = run([1, 2])
    alone = run([1]) + run([2])
    assert both[0]["best_s"] != both[1]["best_s"]  # two different searches
    for a, b in zip(both, alone, strict=True):
        assert a["best_s"] == b["best_s"] and a["evaluations"] == b["evaluations"] == 32
        np.testing.assert_array_equal(a["theta"], b["theta"])
