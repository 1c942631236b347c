"""bench/liquid.py's limit search: restarts in lockstep are the restarts one by one."""

from __future__ import annotations

from functools import partial

import numpy as np

from core.config import make_config
from core.experiments.liquid import LiquidConfig, LiquidTask, RolloutBatcher, run_lockstep
from tests.bench.loading import load_bench

SMALL = {"plant.path_steps": 1000, "costs.cost_steps": 50, "costs.settle_steps": 10}


def test_lockstep_restarts_equal_the_restarts_alone():
    # two restarts (two generations of 16 each) share one batched plant in two threads; each
    # must draw its own samples (with cma's "seed" they share numpy's global RNG: this fails)
    bench = load_bench("liquid", beside=True)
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
