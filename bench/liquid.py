"""Liquid transfer (Sec. 4.4): Algorithm 1's own policy against the best-found limit.

    python bench/liquid.py [--quick] [--seeds S ...]

Every rollout runs the plant of :mod:`core.sim.cup_arm` (the arm's dynamics in MuJoCo under the
iiwa 14's torque-limited servos, a safety stop when a joint exceeds its velocity limit, the slosh
driven by the cup's accelerometer), batched: every trial of every evaluation seed runs in
lockstep (:func:`core.experiments.liquid.run_liquid_seeds`), and the limit search's restarts
too, so the plant takes each step's rollouts as one batch on several MuJoCo threads.

Protocol (bench/protocol.py). The settings are the defaults of ``LiquidConfig`` (8 trials of 150
iterations per seed) and the limit search's constants below, frozen before the evaluation seeds
ran. Tuning seeds 0, 100, 200, 300 and 1000 (1000 was run again after settings changed, so it
counts as a tuning seed); evaluation seeds 3020-3025 (``--quick``: the first two, the same
experiment, the same limit search). Seeds 2000-2004, 3000-3005 and 3010-3015 are spent
(evaluated under earlier limit searches or learner settings) and refused. Trial s of seed r
draws from SeedSequence([r, s]); the limit search's CMA-ES restarts draw from Generators of
seeds 1, 2, ... (its settings were chosen on restarts with seeds 901-910).

Headline: Algorithm 1's final PI2 policy theta_{I+1} of every trial, a policy no learning
rollout ran, evaluated once: ``policy_ratio_to_limit`` (per seed: the mean duration of its
trials' policies over the best-found limit), ``policy_spilled_trials`` (nominal) and
``policy_robust_spilled_trials`` (spilled with the timing 1 % faster or slower), over all
trials of all evaluation seeds; and the spill rate on perturbed plants (fill depth -10 %, the
freeboard -10 % and +10 % (a +10 % depth would overflow the 10 cm cup), slosh damping -20 %
and +20 %). Beside it, not as headline, the handover variants: the shortest and the cheapest
learning rollout the sensor called dry ("shortest_dry", "best_dry"; their evaluation replays a
rollout they were selected on).

The limit, "best found": CMA-ES (``cma``) over the same theta from the demonstration's
profile sped up ``LIMIT_START_SPEEDUP`` (dry), initial step ``LIMIT_SIGMA0``, minimising
T + 20 [spilled] + 2 (U_max - U_0)+, popsize 16, ``LIMIT_EVALUATIONS`` rollouts per restart;
restarts run two at a time until the two shortest agree within 1 % (at most ``MAX_RESTARTS``).
Every restart is reported.

Targets (issue 15): policy_ratio_to_limit_mean <= 1.10 (counted as met only if the limit's
restarts agreed) with no spill at nominal and +-1 % timing, over >= 5 evaluation seeds; full
run <= 10 min.
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from functools import partial  # noqa: E402
from pathlib import Path  # noqa: E402

import mujoco  # noqa: E402
import mujoco.rollout  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import protocol  # noqa: E402  (bench/protocol.py, beside this script)

from core.experiments.liquid import (  # noqa: E402
    LiquidConfig,
    LiquidResult,
    LiquidTask,
    RolloutBatcher,
    run_liquid_seeds,
    run_lockstep,
    uniform_speedup_limit,
)
from core.experiments.liquid.plant import ROLLOUT_THREADS  # noqa: E402
from core.sim.slosh import SloshParams  # noqa: E402

PROTOCOL = protocol.Protocol("liquid", tuning_seeds=(0, 100, 200, 300, 1000),
                             eval_seeds=(3020, 3021, 3022, 3023, 3024, 3025), quick=2)
SPENT_SEEDS = (2000, 2001, 2002, 2003, 2004, 3000, 3001, 3002, 3003, 3004, 3005,
               3010, 3011, 3012, 3013, 3014, 3015)
"""Evaluation seeds of earlier limit searches and learner settings (docs/experiments/liquid.md):
never again."""

LIMIT_EVALUATIONS = 4000
"""CMA-ES rollouts per restart of the limit search (``--quick`` too)."""
LIMIT_START_SPEEDUP = 1.8
"""The limit search starts at the demonstration's profile sped up this much (5.6 s, dry; the
uniform speed-up spills from 2.0x, 5.0 s)."""
LIMIT_SIGMA0 = 0.03
"""CMA-ES's initial step on theta [1/s] (near the start, +0.1 on a weight spills)."""
MAX_RESTARTS = 4
"""Restarts of the limit search at most (two at a time)."""
AGREEMENT = 0.01
"""The two shortest restarts must agree within this fraction."""
TIMING_MARGIN = (0.99, 1.01)
"""Uniform timing perturbations (factors on sigma_dot) the robust figure runs."""
CHUNK = 40
"""Rollouts per plant call when evaluating policies (memory)."""


def perturbed_plants(config: LiquidConfig) -> dict[str, SloshParams]:
    """The perturbed cups: fill depth and freeboard +-10 %, slosh damping +-20 %."""
    cup = config.cup
    freeboard = cup.cup_height - cup.fill_height

    def cup_with(fill: float, damping: float) -> SloshParams:
        return SloshParams(cup.radius, fill, cup.cup_height, damping,
                           ring_width=cup.ring_width, threshold=cup.threshold)

    return {
        "fill_depth_x0.9": cup_with(0.9 * cup.fill_height, cup.damping_ratio),
        "freeboard_x0.9": cup_with(cup.cup_height - 0.9 * freeboard, cup.damping_ratio),
        "freeboard_x1.1": cup_with(cup.cup_height - 1.1 * freeboard, cup.damping_ratio),
        "damping_x0.8": cup_with(cup.fill_height, 0.8 * cup.damping_ratio),
        "damping_x1.2": cup_with(cup.fill_height, 1.2 * cup.damping_ratio),
    }


def simulate_chunked(task: LiquidTask, thetas: np.ndarray, scale: float = 1.0,
                     slosh: SloshParams | None = None):
    """Duration (K,) and spilled (K,) of K policies, CHUNK rollouts per plant call."""
    out = [task.simulate(thetas[i: i + CHUNK], scale, slosh) for i in range(0, len(thetas), CHUNK)]
    return (np.concatenate([o.duration for o in out]), np.concatenate([o.spilled for o in out]),
            sum(o.steps for o in out))


def limit_start(task: LiquidTask) -> np.ndarray:
    """(M,) the limit search's start: the demonstration's profile sped up ``LIMIT_START_SPEEDUP``.

    theta is the least-squares fit of ``LIMIT_START_SPEEDUP`` x sigma_dot_1(sigma) on the path's
    sigma grid (a uniform speed-up is not exactly in the policy's space: sigma_dot = 1 + ...).
    """
    x = task.policy.phase(task.sigma)
    target = LIMIT_START_SPEEDUP * task.sigma_dot(task.theta0[None], x)[0]
    return np.linalg.lstsq(task.policy.features(x), target - 1.0, rcond=None)[0]


def _cma_restart(task: LiquidTask, batcher: RolloutBatcher, evaluations: int, seed: int,
                 start: np.ndarray) -> dict:
    """One CMA-ES restart over theta from ``start`` (M,); the shortest dry rollout it found."""
    import cma

    # its own Generator: with "seed", cma draws from numpy's global RNG, which the restarts
    # running in lockstep threads would share (in whatever order the threads ask)
    rng = np.random.default_rng(seed)
    es = cma.CMAEvolutionStrategy(start, LIMIT_SIGMA0, {
        "popsize": 16, "seed": np.nan, "randn": lambda *shape: rng.standard_normal(shape),
        "verbose": -9, "maxfevals": evaluations})
    best, best_theta, n = np.inf, None, 0
    threshold = task.config.cup.threshold
    while not es.stop():
        x = np.asarray(es.ask())
        tr = batcher(x[:, None, :])
        n += len(x)
        over = np.maximum(tr.max_voltage - threshold, 0.0)
        es.tell(list(x), list(tr.duration + 20.0 * tr.spilled + 2.0 * over))
        dry = ~tr.spilled
        if dry.any() and tr.duration[dry].min() < best:
            j = np.flatnonzero(dry)[np.argmin(tr.duration[dry])]
            best, best_theta = float(tr.duration[j]), x[j][None].copy()
    return {"seed": seed, "best_s": best, "evaluations": n, "theta": best_theta}


def best_found_limit(task: LiquidTask, evaluations: int) -> tuple[dict, RolloutBatcher]:
    """CMA-ES restarts, two at a time in lockstep, until the two shortest agree within 1 %."""
    restarts: list[dict] = []
    total = RolloutBatcher(task.simulate, 0)
    start = limit_start(task)
    while len(restarts) < MAX_RESTARTS:
        seeds = [len(restarts) + 1, len(restarts) + 2]
        batcher = RolloutBatcher(task.simulate, len(seeds))
        restarts += run_lockstep(batcher, [
            partial(_cma_restart, task, batcher, evaluations, s, start) for s in seeds])
        for name in ("rollouts", "simulated", "steps", "batches", "wall_s"):
            setattr(total, name, getattr(total, name) + getattr(batcher, name))
        found = sorted(r["best_s"] for r in restarts)
        print(f"limit search: restarts so far {[round(r['best_s'], 3) for r in restarts]} s",
              file=sys.stderr, flush=True)
        if found[1] <= found[0] * (1.0 + AGREEMENT):
            break
    found = sorted(r["best_s"] for r in restarts)
    best = min(restarts, key=lambda r: r["best_s"])
    return {"limit_s": best["best_s"], "theta": best["theta"], "restarts": restarts,
            "agreed": bool(found[1] <= found[0] * (1.0 + AGREEMENT))}, total


def mujoco_rollout_rate(task: LiquidTask, thetas: np.ndarray) -> float:
    """mujoco.rollout's own arm steps per second on the same model, controls and threads."""
    arm = task.arm
    ref = task.arm_reference(thetas)
    ctrl = arm.servo_ctrl(ref["q"], ref["qd"], ref["tau_ff"])
    init = arm._initial_states(np.broadcast_to(task.joints[0], (len(thetas), 7)))
    datas = [mujoco.MjData(arm.model) for _ in range(min(ROLLOUT_THREADS, len(thetas)))]
    mujoco.rollout.rollout(arm.model, datas, init, ctrl, persistent_pool=len(datas) > 1)
    start = time.perf_counter()
    mujoco.rollout.rollout(arm.model, datas, init, ctrl, persistent_pool=len(datas) > 1)
    return ctrl.shape[0] * ctrl.shape[1] / (time.perf_counter() - start)


def _per_seed(seeds, values: np.ndarray) -> dict[int, float]:
    """Per-seed mean of a (seeds, trials) array."""
    return {s: float(np.mean(v)) for s, v in zip(seeds, values, strict=True)}


def evaluate(task: LiquidTask, results: list[LiquidResult], limit_s: float) -> dict:
    """Every handover's policies at nominal and +-1 % timing; the PI2 policy on perturbed cups."""
    seeds = [r.config.seed for r in results]
    trials = results[0].config.trials
    out: dict = {}
    steps = 0
    for name in ("policy", "shortest_dry", "best_dry"):
        thetas = np.concatenate([r.handover_theta[name] for r in results])
        duration, spilled, n = simulate_chunked(task, thetas)
        steps += n
        wet = spilled.copy()
        for scale in TIMING_MARGIN:
            _, s, n = simulate_chunked(task, thetas, scale)
            steps += n
            wet |= s
        ratio = (duration / limit_s).reshape(len(seeds), trials)
        out[name] = {"duration": duration, "spilled": spilled, "robust_spilled": wet,
                     "ratio_per_seed": _per_seed(seeds, ratio),
                     "duration_per_seed": _per_seed(seeds, duration.reshape(len(seeds), trials))}
    thetas = np.concatenate([r.handover_theta["policy"] for r in results])
    out["perturbed"] = {}
    for name, slosh in perturbed_plants(task.config).items():
        _, s, n = simulate_chunked(task, thetas, 1.0, slosh)
        steps += n
        out["perturbed"][name] = s
    out["steps"] = steps
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    protocol.add_seed_arguments(ap, PROTOCOL)
    args = ap.parse_args()
    seeds = PROTOCOL.seeds(args)
    if set(seeds) & set(SPENT_SEEDS):
        raise protocol.SeedError(f"seeds {sorted(set(seeds) & set(SPENT_SEEDS))} are spent "
                                 f"evaluation seeds; evaluate on new ones")
    start = time.perf_counter()
    config = LiquidConfig()  # the frozen settings
    results, learn = run_liquid_seeds(config, seeds)
    learn_wall = time.perf_counter() - start
    print(f"learning: {len(seeds)} seeds x {config.trials} trials in {learn_wall:.1f} s",
          file=sys.stderr, flush=True)
    task = LiquidTask(config)
    policies = np.concatenate([r.handover_theta["policy"] for r in results])
    probe = policies[: min(len(policies), 32)]
    rollout_rates = [mujoco_rollout_rate(task, probe)]  # measured beside each phase (load)
    t0 = time.perf_counter()
    limit, search = best_found_limit(task, LIMIT_EVALUATIONS)
    limit_wall = time.perf_counter() - t0
    rollout_rates.append(mujoco_rollout_rate(task, probe))
    t0 = time.perf_counter()
    ev = evaluate(task, results, limit["limit_s"])
    limit_margin = ~np.any([task.simulate(limit["theta"][None], s).spilled
                            for s in TIMING_MARGIN])
    uniform = uniform_speedup_limit(task)
    eval_wall = time.perf_counter() - t0
    rollout_rates.append(mujoco_rollout_rate(task, probe))
    rollout_rate = float(np.mean(rollout_rates))
    wall = time.perf_counter() - start
    plant_rate = (learn.steps + search.steps) / (learn.wall_s + search.wall_s)

    pol = ev["policy"]
    _print_table(results, ev, limit, config)
    perturbed = {k: float(np.mean(v)) for k, v in ev["perturbed"].items()}
    n_trials = int(pol["spilled"].size)
    print(f"demonstration {results[0].initial_duration:.3f} s; uniform speed-up limit "
          f"{uniform:.3f} s; best-found limit {limit['limit_s']:.3f} s "
          f"(restarts {[round(r['best_s'], 3) for r in limit['restarts']]}, "
          f"agreed within 1 %: {limit['agreed']}; dry at +-1 %: {bool(limit_margin)})")
    print(f"PI2 policy / limit {np.mean(list(pol['ratio_per_seed'].values())):.3f}; spilled "
          f"{int(pol['spilled'].sum())}/{n_trials} nominal, "
          f"{int(pol['robust_spilled'].sum())}/{n_trials} at +-1 %; perturbed spill rates "
          f"{ {k: round(v, 3) for k, v in perturbed.items()} }")
    print(f"wall {wall:.1f} s (learning {learn_wall:.1f}, limit {limit_wall:.1f}, evaluation "
          f"{eval_wall:.1f}); plant {plant_rate:.0f} arm steps/s, mujoco.rollout alone "
          f"{rollout_rate:.0f} steps/s ({ROLLOUT_THREADS} threads); learner rollouts "
          f"{learn.rollouts} asked, {learn.simulated} simulated in {learn.batches} batches")
    ratio = protocol.headline("policy_ratio_to_limit", pol["ratio_per_seed"])
    out = {
        "bench": "liquid",
        **PROTOCOL.fields(seeds, args.quick),
        "trials_per_seed": config.trials,
        **ratio,
        **protocol.headline("policy_duration_s", pol["duration_per_seed"]),
        "policy_spilled_trials": int(pol["spilled"].sum()),
        "policy_robust_spilled_trials": int(pol["robust_spilled"].sum()),
        "policy_trials": n_trials,
        "policy_perturbed_spill_rate": perturbed,
        "policy_perturbed_spill_rate_all": float(np.mean(list(perturbed.values()))),
        **protocol.headline("shortest_dry_ratio_to_limit", ev["shortest_dry"]["ratio_per_seed"]),
        "shortest_dry_spilled_trials": int(ev["shortest_dry"]["spilled"].sum()),
        "shortest_dry_robust_spilled_trials": int(ev["shortest_dry"]["robust_spilled"].sum()),
        **protocol.headline("best_dry_ratio_to_limit", ev["best_dry"]["ratio_per_seed"]),
        "best_dry_spilled_trials": int(ev["best_dry"]["spilled"].sum()),
        "best_dry_robust_spilled_trials": int(ev["best_dry"]["robust_spilled"].sum()),
        "limit": "best found",
        "limit_duration_s": round(limit["limit_s"], 4),
        "limit_restarts": [{"seed": r["seed"], "best_s": round(r["best_s"], 4),
                            "evaluations": r["evaluations"]} for r in limit["restarts"]],
        "limit_agreed_within_1pct": limit["agreed"],
        "limit_dry_at_1pct": bool(limit_margin),
        "uniform_speedup_limit_s": round(uniform, 4),
        "demo_duration_s": round(results[0].initial_duration, 4),
        "rollouts_per_trial": int(results[0].rollouts.max()),
        "learner_rollouts": learn.rollouts,
        "learner_rollouts_simulated": learn.simulated,
        "plant_steps_per_s": round(plant_rate),
        "rollout_steps_per_s": round(rollout_rate),
        "rollout_steps_per_s_each": [round(r) for r in rollout_rates],
        "plant_to_rollout_rate": round(plant_rate / rollout_rate, 3),
        "learn_plant_wall_s": round(learn.wall_s, 1),
        "limit_plant_wall_s": round(search.wall_s, 1),
        "eval_wall_s": round(eval_wall, 1),
        "limit_start_speedup": LIMIT_START_SPEEDUP,
        "limit_sigma0": LIMIT_SIGMA0,
        "limit_evaluations_per_restart": LIMIT_EVALUATIONS,
        "spent_seeds": list(SPENT_SEEDS),
        "rollout_threads": ROLLOUT_THREADS,
        "learn_wall_s": round(learn_wall, 1),
        "limit_wall_s": round(limit_wall, 1),
        "wall_s": round(wall, 1),
        "cpu_s": round(time.process_time(), 1),
        "targets_met": {
            # a ratio to a limit whose restarts disagree measures the search, not the policy
            "ratio_le_1.10": bool(ratio["policy_ratio_to_limit_mean"] <= 1.10
                                  and limit["agreed"]),
            "no_spill_nominal": int(pol["spilled"].sum()) == 0,
            "no_spill_1pct": int(pol["robust_spilled"].sum()) == 0,
            "eval_seeds_ge_5": len(seeds) >= 5,
            "wall_le_600s": wall <= 600.0,
        },
    }
    print(json.dumps(out))


def _print_table(results: list[LiquidResult], ev: dict, limit: dict,
                 config: LiquidConfig) -> None:
    """One row per trial: the PI2 policy, the handover variants."""
    cup = config.cup
    print(f"liquid transfer, {config.trials} trials x {config.learner.iterations} iterations per "
          f"seed; fill {cup.fill_height * 100:.1f} cm of {cup.cup_height * 100:.0f} cm, "
          f"R = {cup.radius * 100:.0f} cm; limit (best found) {limit['limit_s']:.3f} s")
    print(f"{'seed':>5} {'trial':>5} {'PI2 policy [s]':>14} {'spill':>5} {'+-1%':>5} "
          f"{'shortest dry [s]':>16} {'+-1%':>5} {'best dry [s]':>12} {'switch':>6}")
    k = 0
    for r in results:
        for s in range(config.trials):
            pol, sd, bd = ev["policy"], ev["shortest_dry"], ev["best_dry"]
            switch = r.switch_iteration[s]
            print(f"{r.config.seed:>5} {s:>5} {pol['duration'][k]:>14.3f} "
                  f"{int(pol['spilled'][k]):>5} {int(pol['robust_spilled'][k]):>5} "
                  f"{sd['duration'][k]:>16.3f} {int(sd['robust_spilled'][k]):>5} "
                  f"{bd['duration'][k]:>12.3f} {'never' if switch is None else switch:>6}")
            k += 1


if __name__ == "__main__":
    main()
