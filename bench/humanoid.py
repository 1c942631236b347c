"""Benchmark: a person's real motion capture on the G1, direct copy vs balanced, then PoWER.

Motions (default): four real motion-capture clips of the DeepMimic humanoid shipped in the
pybullet wheel (core.experiments.humanoid.motions.CLIPS, each with its source): a stance with
the feet planted (punch_stance), a squat (jump_crouch), a kick with a step (kick) and steps
(walk). The scripted motions (boxing, waving_squat) stay test fixtures.

For each motion and evaluation seed: the direct copy, the balanced transfer (the task-priority
controller, Eq. (63), with changing support where the person lifts a foot), then PoWER on the
balanced DMP. ``learned`` is PoWER's last iterate, ``chosen`` the iterate handed over (the best
whose Delta_ZMP does not rise). zmp_inside_fraction is measured against the support polygon in
force at each sample (the hull of the loaded sole sensors); Delta_d on the executed joints.

Seeds (bench/protocol.py): the settings were chosen on the tuning seeds only
(docs/experiments/humanoid.md), then frozen; the evaluation seeds are run once. ``--quick``
runs the first evaluation seed with the same settings, ``--seeds`` any others (tuning seeds are
refused); ``--tune`` runs the tuning seeds, ``--smoke`` the first of them for a few iterations.
Each motion's PoWER change of Delta_d and Delta_ZMP is reported as the mean over the seeds run,
with its 95 % interval and per-seed values.

Targets: on the planted and squat clips the balanced transfer never falls and keeps the ZMP
inside on every sample; PoWER's last iterate lowers Delta_d by >= 30 % without raising
Delta_ZMP; the controller step <= 200 us mean (measured beside one MuJoCo step of the same
robot, in the same run; wall time, with the thread's CPU time beside it, which leaves out what
other processes on a shared machine took meanwhile). Stretch: the kick and step clips stay up
with the ZMP inside the current support on >= 95 % of the samples.

Usage: python bench/humanoid.py [--quick | --seeds S ... | --tune | --smoke] [--motions a,b]
       [--out DIR]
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

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from protocol import Protocol, add_seed_arguments, headline  # noqa: E402  (bench/protocol.py)

from core.config import config_to_dict, make_config  # noqa: E402
from core.experiments.humanoid import HumanoidConfig, plot_humanoid, run_humanoid  # noqa: E402
from core.experiments.humanoid.motions import CLIPS, MOTIONS  # noqa: E402
from core.jsonsafe import jsonable  # noqa: E402
from core.sim.humanoid import Humanoid  # noqa: E402

# Seed 100 was seen in a quick run before the settings froze, seed 200 evaluated the controller
# that clipped joints after integrating, seeds 201-205 the exploration and lambda before they
# were tuned again (legs' null space, feed-forward, lambda 0.3): all spent
# (docs/experiments/humanoid.md).
PROTOCOL = Protocol("humanoid", tuning_seeds=(1, 2), eval_seeds=(211, 212, 213, 214, 215),
                    quick=1)
TUNING_SEEDS, EVAL_SEEDS = PROTOCOL.tuning_seeds, PROTOCOL.eval_seeds
ITERATIONS, SMOKE_ITERATIONS = 40, 3
FIELDS = ("fell", "zmp_inside_fraction", "delta_d", "delta_zmp")


def _mj_step_us(h: Humanoid, n: int = 2000) -> tuple[float, float]:
    """Mean wall and CPU time of one MuJoCo step of the G1 standing [us] (a control step's peer)."""
    data = mujoco.MjData(h.model)
    data.qpos[:] = h.standing_qpos(h.stance_joints())
    tic, cpu = time.perf_counter(), time.thread_time()
    for _ in range(n):
        mujoco.mj_step(h.model, data)
    return (time.perf_counter() - tic) / n * 1e6, (time.thread_time() - cpu) / n * 1e6


def _row(name: str, kind: str, m) -> str:
    return (f"{name:13s} {kind:9s} {str(m.fell):>5s} {m.zmp_inside_fraction:7.3f} "
            f"{m.delta_d:9.4f} {m.delta_zmp:10.6f} {m.max_zmp_distance:8.4f}")


def _measure(m) -> dict:
    return {k: getattr(m, k) for k in FIELDS}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_seed_arguments(parser, PROTOCOL)
    parser.add_argument("--tune", action="store_true", help="run the tuning seeds instead")
    parser.add_argument("--smoke", action="store_true",
                        help="the first tuning seed, a few iterations: does it run at all")
    parser.add_argument("--motions", default=",".join(CLIPS),
                        help=f"comma-separated, from {sorted(MOTIONS)}")
    parser.add_argument("--out", type=Path, default=None, help="write result JSON and PNGs here")
    parser.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                        help="a config change to try on the tuning seeds (refused otherwise)")
    args = parser.parse_args()
    motions = [m for m in args.motions.split(",") if m]
    evaluating = not (args.smoke or args.tune)
    seeds = (TUNING_SEEDS[:1] if args.smoke else TUNING_SEEDS if args.tune
             else PROTOCOL.seeds(args))
    if args.set and evaluating:
        parser.error("--set changes settings: only on the tuning seeds (--tune or --smoke)")
    changes = dict(item.split("=", 1) for item in args.set)
    iterations = SMOKE_ITERATIONS if args.smoke else ITERATIONS
    frozen = make_config(HumanoidConfig, {"learner.iterations": iterations, **changes})
    tic = time.perf_counter()
    results, times, cpu_times, medians = {}, [], [], []
    for motion in motions:
        for seed in seeds:
            config = make_config(HumanoidConfig, {**config_to_dict(frozen), "seed": seed,
                                                  "motions": [motion]})
            result = run_humanoid(config)
            results[(motion, seed)] = result
            times.append(result.controller_step_us)
            cpu_times.append(result.controller_step_cpu_us)
            medians.append(result.controller_step_median_us)
            if args.out is not None:
                args.out.mkdir(parents=True, exist_ok=True)
                (args.out / f"humanoid_{motion}_{seed}.json").write_text(
                    json.dumps(result.to_dict()))
                plot_humanoid(result, args.out)
    wall = time.perf_counter() - tic
    mj_us, mj_cpu_us = _mj_step_us(Humanoid())
    config = frozen
    role = "evaluation" if evaluating else "tuning"
    print(f"humanoid imitation of real motion capture, G1 in MuJoCo, seeds {list(seeds)} "
          f"({role}; tuning {list(TUNING_SEEDS)}, evaluation {list(EVAL_SEEDS)}), "
          f"{iterations} PoWER iterations x {config.learner.rollouts} trials, lambda "
          f"{config.reward.zmp_weight}, scale pairing '{config.reward.scale_pairing}'")
    print("ZMP in: inside the support polygon in force; Delta_d on the executed joints")
    print(f"{'motion':13s} {'run':9s} {'fell':>5s} {'ZMP in':>7s} {'Delta_d':>9s} "
          f"{'Delta_ZMP':>10s} {'max|e|':>8s}")
    out: dict = {"direct": {k: {} for k in FIELDS}, "balanced": {k: {} for k in FIELDS},
                 "learned": {k: {} for k in FIELDS}, "chosen": {k: {} for k in FIELDS}}
    extra: dict = {"sources": {}, "rollouts": {}, "what": {}, "stance": {}, "lifts": {},
                   "legs_share": {}, "kept_updates": {}, "chosen_iteration": {}}
    targets: dict = {}
    changes_d: dict = {motion: {} for motion in motions}
    changes_zmp: dict = {motion: {} for motion in motions}
    for (motion, seed), result in results.items():
        [m] = result.motions
        key = motion if len(seeds) == 1 else f"{motion}@{seed}"
        runs = {"direct": m.direct, "balanced": m.balanced, "learned": m.curve[-1],
                "chosen": m.learned}
        for kind, measures in runs.items():
            print(_row(key, kind, measures))
            for k, v in _measure(measures).items():
                out[kind][k][key] = v
        extra["sources"][key] = m.source
        extra["rollouts"][key] = m.rollouts
        extra["what"][key] = MOTIONS[motion].what
        extra["stance"][key] = m.stance
        extra["legs_share"][key] = m.legs_share
        extra["kept_updates"][key] = m.kept_updates
        extra["chosen_iteration"][key] = m.chosen_iteration
        extra["lifts"][key] = m.lifts
        initial = m.curve[0]
        d_change = m.curve[-1].delta_d / initial.delta_d - 1
        z_change = m.curve[-1].delta_zmp / initial.delta_zmp - 1
        changes_d[motion][seed] = d_change
        changes_zmp[motion][seed] = z_change
        print(f"{'':13s} PoWER's last iterate vs the balanced DMP: Delta_d {d_change:+.1%}, "
              f"Delta_ZMP {z_change:+.1%}; {m.rollouts} rollouts, {m.lifts} lifts planned")
        bal = m.balanced
        stable = not bal.fell and bal.zmp_inside_fraction == 1.0
        what = MOTIONS[motion].what
        targets[key] = {
            "balanced_never_falls_zmp_always_inside": stable if what in ("planted", "squat")
            else None,
            "learned_delta_d_down_30pct_zmp_not_up": bool(
                m.curve[-1].delta_d <= 0.7 * initial.delta_d
                and m.curve[-1].delta_zmp <= initial.delta_zmp and not m.curve[-1].fell),
            "stretch_stays_up_zmp_inside_95pct": bool(not bal.fell
                                                      and bal.zmp_inside_fraction >= 0.95)
            if what in ("kick", "steps") else None,
        }
    headlines: dict = {}
    for motion in motions:
        headlines.update(headline(f"{motion}_learned_delta_d_change", changes_d[motion]))
        headlines.update(headline(f"{motion}_learned_delta_zmp_change", changes_zmp[motion]))
    step_us, cpu_us = float(np.mean(times)), float(np.mean(cpu_times))
    targets["controller_step_le_200us"] = step_us <= 200.0
    print(f"controller step: mean {step_us:.0f} us wall (median {np.mean(medians):.0f}), "
          f"{cpu_us:.0f} us CPU; one MuJoCo step of the G1 {mj_us:.0f} us wall, {mj_cpu_us:.0f} "
          f"us CPU (ratio {step_us / mj_us:.1f} wall, {cpu_us / mj_cpu_us:.1f} CPU); "
          f"wall time {wall:.0f} s")
    print(json.dumps(jsonable({"bench": "humanoid", "motions": motions, **out, **extra,
                      "controller_step_us": step_us, "mj_step_us": mj_us,
                      "controller_step_per_mj_step": step_us / mj_us,
                      "controller_step_median_us": float(np.mean(medians)),
                      "controller_step_cpu_us": cpu_us, "mj_step_cpu_us": mj_cpu_us,
                      "controller_step_per_mj_step_cpu": cpu_us / mj_cpu_us,
                      **headlines, **PROTOCOL.fields(seeds if evaluating else (), args.quick),
                      "seeds_run": list(seeds), "role": role, "iterations": iterations,
                      "targets": targets, "wall_s": wall,
                      "settings": config_to_dict(frozen)}), allow_nan=False))


if __name__ == "__main__":
    main()
