"""Liquid transfer (Sec. 4.4): learned duration vs the demonstration and the brute-force limit.

    python bench/liquid.py [--quick]

Every rollout runs the plant of :mod:`core.sim.cup_arm`: the arm's dynamics in MuJoCo under
torque-limited joint servos (the iiwa 14 R820's torques), a safety stop (a failed, spilled trial)
when a joint exceeds the iiwa's velocity limit, and the slosh driven by the cup's accelerometer.
The learner and both limits see the same plant, so no profile the arm cannot execute counts.

1. Algorithm 1 (knowledge base -> ILC -> PI2), ``trials`` learning trials of 58 iterations:
   with the initial trial and the final evaluation, 60 rollouts per trial.
2. The uniform speed-up limit: the demonstrated profile sigma_dot x c, bisection on c.
3. The physical limit for the same path, speed parameterisation and spill criterion
   (``LiquidTask.simulate``, max U_s > U_0): CMA-ES (``cma``) over the same theta, from the
   demonstration's profile, minimising T + 20 [spilled] + 2 (U_max - U_0)+ with many more
   rollouts (popsize 16, batched), two restarts of ``LIMIT_EVALUATIONS`` each; the shortest
   dry duration.
4. The robust limit: the same search, but a profile counts as dry only if it is also dry with
   its timing 1 % slower and 1 % faster (sigma_dot x 0.99 and x 1.01). The nominal limit is
   knife-edge (its own x 0.99 or x 1.01 spills); both are reported, and the learned policies'
   own +-1 % robustness too. Two restarts of ``ROBUST_EVALUATIONS`` candidates (3 rollouts each).
Targets (issue 07): ratio <= 0.29 with no spill in any trial within 60 rollouts, and learned
duration <= 1.10 x the limit (the nominal, brute-force limit; the robust one is reported beside).

Seeds. The learner's settings (ILC gains and floor, exploration std, decay and shape rate, N_b,
the handover) were chosen on eight-trial runs with seeds 0, 100, 200 and 300 (earlier settings
on seeds 0 and 100); the benchmark's trials use seed 1000 (trial s draws from
SeedSequence([1000, s])), never used for choosing settings. The knowledge-base and ILC phases
are deterministic (the same in every trial and every seed); only the random-exploration phase
depends on the seed.

Handover. Each trial hands over its shortest learning trial that the spill sensor called dry
(``LiquidConfig.handover``, "shortest_dry"); the final evaluation rollout runs it again. Algorithm
1's own last PI2 policy is simulated beside it for the record ("policy_*" in the JSON).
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

from core.experiments.liquid import (  # noqa: E402
    LiquidConfig,
    LiquidResult,
    LiquidTask,
    run_liquid,
    uniform_speedup_limit,
)

EVAL_SEED = 1000
"""Seed of the benchmark's learning trials; settings were chosen on seeds 0, 100, 200, 300."""

TUNING_SEEDS = (0, 100, 200, 300)
"""Seeds of the runs the learner's settings were chosen on."""

LIMIT_EVALUATIONS = 3000
"""CMA-ES rollouts per restart of the brute-force limit (two restarts: 100x the learner's 60)."""

ROBUST_EVALUATIONS = 2000
"""CMA-ES candidates per restart of the robust limit (two restarts; 3 rollouts each)."""

TIMING_MARGIN = (0.99, 1.01)
"""Uniform timing perturbations (factors on sigma_dot) a robust profile must survive dry."""


def _evaluate(task: LiquidTask, x: np.ndarray, scales: tuple[float, ...]) -> tuple:
    """Duration (K,), spilled at any scale (K,), worst (U_max - U_0)+ (K,), steps."""
    runs = [task.simulate(x[:, None, :], s) for s in (1.0, *scales)]
    wet = np.any([r.spilled for r in runs], axis=0)
    over = np.max([np.maximum(r.max_voltage - task.config.cup.threshold, 0.0) for r in runs], 0)
    return runs[0].duration, wet, over, sum(r.steps for r in runs)


def brute_force_limit(task: LiquidTask, evaluations: int, seeds: tuple[int, ...],
                      scales: tuple[float, ...] = ()) -> dict:
    """Shortest dry duration found by CMA-ES over theta (batched populations).

    Args:
        task: the task (same theta, same simulation, same spill criterion as the learner).
        evaluations: CMA-ES evaluations per restart.
        seeds: CMA-ES seeds, one restart each.
        scales: extra sigma_dot factors at which a candidate must also stay dry (robust limit).

    Returns:
        "limit_s", its "theta" (1, M), "evaluations", "steps_per_s".
    """
    import cma

    best, best_theta, steps, wall = np.inf, None, 0, 0.0
    for seed in seeds:
        es = cma.CMAEvolutionStrategy(task.theta0[0], 0.1, {
            "popsize": 16, "seed": seed, "verbose": -9, "maxfevals": evaluations})
        while not es.stop():
            x = np.asarray(es.ask())
            t0 = time.perf_counter()
            duration, wet, over, n = _evaluate(task, x, scales)
            wall += time.perf_counter() - t0
            steps += n
            es.tell(list(x), list(duration + 20.0 * wet + 2.0 * over))
            if (~wet).any() and duration[~wet].min() < best:
                j = np.flatnonzero(~wet)[np.argmin(duration[~wet])]
                best, best_theta = float(duration[j]), x[j][None].copy()
    return {"limit_s": best, "theta": best_theta, "evaluations": evaluations * len(seeds),
            "steps_per_s": steps / wall}


def dry_under_timing_margin(task: LiquidTask, thetas: np.ndarray) -> np.ndarray:
    """(K,) whether each policy (K, 1, M) stays dry at sigma_dot x 0.99 and x 1.01."""
    return ~np.any([task.simulate(thetas, s).spilled for s in TIMING_MARGIN], axis=0)


def end_speeds(task: LiquidTask, theta: np.ndarray) -> tuple[float, float]:
    """Cup speed [m/s] at the start and at the end of the path (a jump from / to rest)."""
    p = task.profile(theta)
    return float(p[0]), float(p[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="2 trials, a short CMA-ES")
    ap.add_argument("--seed", type=int, default=EVAL_SEED,
                    help=f"seed of the learning trials (default {EVAL_SEED}: never used for "
                         f"choosing settings; {TUNING_SEEDS} were)")
    args = ap.parse_args()
    trials = 2 if args.quick else 8
    evals = 400 if args.quick else LIMIT_EVALUATIONS
    robust_evals = 300 if args.quick else ROBUST_EVALUATIONS
    config = LiquidConfig(seed=args.seed, trials=trials)
    t0 = time.perf_counter()
    res = run_liquid(config)
    learn_wall = time.perf_counter() - t0
    s = res.summary()
    task = LiquidTask(config)
    uniform = uniform_speedup_limit(task)
    t0 = time.perf_counter()
    limit = brute_force_limit(task, evals, (1, 2))
    robust = brute_force_limit(task, robust_evals, (1, 2), TIMING_MARGIN)
    cma_wall = time.perf_counter() - t0
    learned = s["learned_duration_s"]
    ratio_limit = learned / limit["limit_s"]
    ratio_robust = learned / robust["limit_s"]
    limit_margin = bool(dry_under_timing_margin(task, limit["theta"][None])[0])
    learned_margin = dry_under_timing_margin(task, res.final_theta)
    _print_table(res, config, args.seed, learned_margin)
    print(f"demonstration                  {res.initial_duration:8.3f} s")
    print(f"knowledge base                 {np.round(res.knowledge_base_durations, 2)} s")
    print(f"learned (mean +- std)          {learned:8.3f} +- {s['learned_duration_std_s']:.3f} s"
          f"   ratio {s['ratio']:.3f} (target <= 0.29)")
    print(f"uniform speed-up limit         {uniform:8.3f} s")
    print(f"brute-force limit (CMA-ES)     {limit['limit_s']:8.3f} s   "
          f"({limit['evaluations']} rollouts)   learned / limit {ratio_limit:.3f} "
          f"(target <= 1.10); dry at +-1 % timing: {limit_margin}")
    print(f"robust limit (dry at +-1 %)    {robust['limit_s']:8.3f} s   "
          f"({robust['evaluations']} candidates x 3 rollouts)   learned / robust "
          f"{ratio_robust:.3f}")
    plant = {}
    for name, theta in (("learned (trial 0)", res.final_theta[0]),
                        ("brute-force limit", limit["theta"]), ("robust limit", robust["theta"])):
        a, b = end_speeds(task, theta)
        tr = task.simulate(theta[None])
        plant[name] = tr
        print(f"{name:<18} cup speed at start / end {a:.3f} / {b:.3f} m/s; max |q'| / limit "
              f"{tr.velocity_ratio[0]:.2f}, max |tau| / limit {tr.torque_ratio[0]:.2f}, "
              f"tracking error {tr.tracking_error[0] * 1e3:.1f} mm")
    print(f"wall: learning {learn_wall:.1f} s, CMA-ES {cma_wall:.1f} s; "
          f"arm + slosh {limit['steps_per_s']:.0f} arm steps/s (batches of 16)")
    out = {
        "bench": "liquid",
        "trials": trials,
        "seed": args.seed,
        "tuning_seeds": list(TUNING_SEEDS),
        "demo_duration_s": round(res.initial_duration, 4),
        "learned_duration_s": round(learned, 4),
        "ratio": round(s["ratio"], 4),
        "spilled_trials": s["spilled_trials"],
        "rollouts": s["rollouts"],
        "handover": s["handover"],
        "shortest_dry_duration_s": round(s["best_dry_duration_s"], 4),
        "policy_duration_s": round(s["policy_duration_s"], 4),
        "policy_spilled_trials": s["policy_spilled_trials"],
        "limit_duration_s": round(limit["limit_s"], 4),
        "ratio_to_limit": round(ratio_limit, 4),
        "limit_dry_at_1pct": limit_margin,
        "robust_limit_duration_s": round(robust["limit_s"], 4),
        "ratio_to_robust_limit": round(ratio_robust, 4),
        "learned_dry_at_1pct_trials": int(np.sum(learned_margin)),
        "uniform_speedup_limit_s": round(uniform, 4),
        "limit_evaluations": limit["evaluations"],
        "robust_limit_rollouts": robust["evaluations"] * (1 + len(TIMING_MARGIN)),
        "limit_joint_speed_ratio": round(float(plant["brute-force limit"].velocity_ratio[0]), 3),
        "limit_torque_ratio": round(float(plant["brute-force limit"].torque_ratio[0]), 3),
        "sim_steps_per_s": round(limit["steps_per_s"]),
    }
    print(json.dumps(out))


def _print_table(res: LiquidResult, config: LiquidConfig, seed: int, margin: np.ndarray) -> None:
    """One row per learning trial."""
    cup = config.cup
    print(f"liquid transfer, {config.trials} learning trials of {config.learner.iterations} "
          f"iterations (evaluation seed {seed}; settings chosen on seeds {TUNING_SEEDS}); fill "
          f"{cup.fill_height * 100:.1f} cm of {cup.cup_height * 100:.0f} cm, "
          f"R = {cup.radius * 100:.0f} cm; handover {config.handover!r}")
    print(f"{'trial':>5} {'learned T [s]':>13} {'spilled':>8} {'dry +-1%':>8} "
          f"{'best dry [s]':>12} {'PI2 policy [s]':>14} {'switch it.':>10} {'rollouts':>8}")
    for k in range(config.trials):
        wet = "x" if res.policy_spilled[k] else " "
        print(f"{k:>5} {res.final_duration[k]:>13.3f} {int(res.final_spilled[k]):>8d} "
              f"{int(margin[k]):>8d} {res.best_dry_duration[k]:>12.3f} "
              f"{res.policy_duration[k]:>13.3f}{wet} "
              f"{_never(res.switch_iteration[k]):>10} {res.rollouts[k]:>8d}")


def _never(switch: int | None) -> str:
    """A switch iteration as printed: "never" for a trial that stayed in the ILC phase."""
    return "never" if switch is None else str(switch)


if __name__ == "__main__":
    main()
