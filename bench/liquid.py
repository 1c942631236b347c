"""Liquid transfer (Sec. 4.4): learned duration vs the demonstration and the brute-force limit.

    python bench/liquid.py [--quick]

1. Algorithm 1 (knowledge base -> ILC -> PI2), ``trials`` learning trials of 58 iterations:
   with the initial trial and the final evaluation, 60 rollouts per trial.
2. The uniform speed-up limit: the demonstrated profile sigma_dot x c, bisection on c.
3. The physical limit for the same path and speed parameterisation: CMA-ES (``cma``) over the
   same theta, from the demonstration's profile, minimising T + 20 [spilled] + 2 (U_max - U_0)+
   with many more rollouts (popsize 16, batched), two restarts; the shortest dry duration.
Targets (issue 07): ratio <= 0.29 with no spill in any trial within 60 rollouts, and learned
duration <= 1.10 x the limit.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.experiments.liquid_transfer import (  # noqa: E402
    LiquidConfig,
    LiquidTask,
    run_liquid,
    uniform_speedup_limit,
)


def brute_force_limit(task: LiquidTask, evaluations: int, seeds: tuple[int, ...]) -> dict:
    """Shortest dry duration found by CMA-ES over theta (batched populations)."""
    import cma

    u0 = task.config.threshold
    best, steps, wall = np.inf, 0, 0.0
    for seed in seeds:
        es = cma.CMAEvolutionStrategy(task.theta0[0], 0.1, {
            "popsize": 16, "seed": seed, "verbose": -9, "maxfevals": evaluations})
        while not es.stop():
            x = np.asarray(es.ask())
            t0 = time.perf_counter()
            r = task.simulate(x[:, None, :])
            wall += time.perf_counter() - t0
            steps += r.steps
            f = r.duration + 20.0 * r.spilled + 2.0 * np.maximum(r.max_voltage - u0, 0.0)
            es.tell(list(x), list(f))
            dry = ~r.spilled
            if dry.any() and r.duration[dry].min() < best:
                best = float(r.duration[dry].min())
    return {"limit_s": best, "evaluations": evaluations * len(seeds),
            "steps_per_s": steps / wall}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="2 trials, a short CMA-ES")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    trials = 2 if args.quick else 8
    evals = 800 if args.quick else 4000
    config = LiquidConfig(seed=args.seed, trials=trials)
    t0 = time.perf_counter()
    res = run_liquid(config)
    learn_wall = time.perf_counter() - t0
    s = res.summary()
    task = LiquidTask(config)
    uniform = uniform_speedup_limit(task)
    t0 = time.perf_counter()
    limit = brute_force_limit(task, evals, (1, 2))
    cma_wall = time.perf_counter() - t0
    learned = s["learned_duration_s"]
    ratio_limit = learned / limit["limit_s"]

    print(f"liquid transfer, {trials} learning trials of {config.iterations} iterations "
          f"(seed {args.seed}); fill {config.fill_height * 100:.1f} cm of "
          f"{config.cup_height * 100:.0f} cm, R = {config.radius * 100:.0f} cm")
    print(f"{'trial':>5} {'learned T [s]':>13} {'spilled':>8} {'best dry [s]':>12} "
          f"{'switch it.':>10} {'rollouts':>8}")
    for k in range(trials):
        print(f"{k:>5} {res.final_duration[k]:>13.3f} {int(res.final_spilled[k]):>8d} "
              f"{res.best_dry_duration[k]:>12.3f} {res.switch_iteration[k]:>10d} "
              f"{res.rollouts[k]:>8d}")
    print(f"demonstration                  {res.initial_duration:8.3f} s")
    print(f"knowledge base                 {np.round(res.knowledge_base_durations, 2)} s")
    print(f"learned (mean +- std)          {learned:8.3f} +- {s['learned_duration_std_s']:.3f} s"
          f"   ratio {s['ratio']:.3f} (target <= 0.29)")
    print(f"uniform speed-up limit         {uniform:8.3f} s")
    print(f"brute-force limit (CMA-ES)     {limit['limit_s']:8.3f} s   "
          f"({limit['evaluations']} rollouts)   learned / limit {ratio_limit:.3f} "
          f"(target <= 1.10)")
    print(f"wall: learning {learn_wall:.1f} s, CMA-ES {cma_wall:.1f} s; "
          f"slosh sim {limit['steps_per_s']:.0f} steps/s (batches of 16)")
    out = {
        "bench": "liquid",
        "trials": trials,
        "demo_duration_s": round(res.initial_duration, 4),
        "learned_duration_s": round(learned, 4),
        "ratio": round(s["ratio"], 4),
        "spilled_trials": s["spilled_trials"],
        "rollouts": s["rollouts"],
        "limit_duration_s": round(limit["limit_s"], 4),
        "ratio_to_limit": round(ratio_limit, 4),
        "uniform_speedup_limit_s": round(uniform, 4),
        "sim_steps_per_s": round(limit["steps_per_s"]),
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
