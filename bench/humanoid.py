"""Benchmark: balanced whole-body imitation on the G1, then PoWER (issue 08).

Runs core.experiments.humanoid for boxing and waving while squatting and checks the
targets: the balanced transfer never falls and keeps the ZMP inside the support polygon on every
sample; the direct copy falls or leaves it on at least one motion; learning lowers Delta_d by at
least 30 % without raising Delta_ZMP (and lowers Delta_ZMP by 30 % for waving); one controller
step takes at most 1 ms. Delta_d is Eq. (66) on the joints the robot executed in MuJoCo (the
same rollout whose sole sensors give Delta_ZMP); the commanded joints' Delta_d is printed beside it
("delta_d_command"). The benchmark evaluates seed 0, which the settings were not tuned on
(docs/experiments/humanoid.md).

Usage: python bench/humanoid.py [--quick] [--seed N] [--out DIR]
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

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from core.experiments.humanoid import (  # noqa: E402
    HumanoidConfig,
    LearnerConfig,
    plot_humanoid,
    run_humanoid,
)


def _per_motion(result, part: str, field: str) -> dict:
    return {m.motion: getattr(getattr(m, part), field) for m in result.motions}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a few learning iterations only")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="write result JSON and PNGs here")
    args = parser.parse_args()
    config = HumanoidConfig(seed=args.seed,
                            learner=LearnerConfig(iterations=6 if args.quick else 100))
    tic = time.perf_counter()
    result = run_humanoid(config)
    wall = time.perf_counter() - tic

    learner, reward = config.learner, config.reward
    print(f"humanoid imitation, G1 in MuJoCo, seed {args.seed}, {learner.iterations} PoWER "
          f"iterations x {learner.rollouts} trials, lambda waving {reward.zmp_weight_waving} / "
          f"boxing {reward.zmp_weight_boxing}, scale pairing '{reward.scale_pairing}'")
    print("Delta_d: Eq. (66) on the executed (measured) joints; Delta_d cmd: on the commanded")
    print(f"{'motion':14s} {'run':9s} {'fell':>5s} {'ZMP in':>7s} {'Delta_d':>10s} "
          f"{'Delta_d cmd':>11s} {'Delta_ZMP':>10s} {'max|CoP-MSP|':>13s}")
    for m in result.motions:
        for name in ("direct", "balanced", "initial", "learned"):
            r = getattr(m, name)
            print(f"{m.motion:14s} {name:9s} {str(r.fell):>5s} {r.zmp_inside_fraction:7.3f} "
                  f"{r.delta_d:10.5f} {r.delta_d_command:11.5f} {r.delta_zmp:10.6f} "
                  f"{r.max_zmp_distance:13.4f}")
        d_change = m.learned.delta_d / m.initial.delta_d - 1
        z_change = m.learned.delta_zmp / m.initial.delta_zmp - 1
        print(f"{'':14s} learning: Delta_d {d_change:+.1%}, Delta_ZMP {z_change:+.1%} "
              f"(vs the initial DMP)")
    print(f"controller step: mean {result.controller_step_us:.0f} us, p99 "
          f"{result.controller_step_p99_us:.0f} us, max {result.controller_step_max_us:.0f} us; "
          f"wall time {wall:.0f} s")

    learned = {"delta_d": _per_motion(result, "learned", "delta_d"),
               "delta_zmp": _per_motion(result, "learned", "delta_zmp"),
               "initial_delta_d": _per_motion(result, "initial", "delta_d"),
               "initial_delta_zmp": _per_motion(result, "initial", "delta_zmp"),
               "delta_d_command": _per_motion(result, "learned", "delta_d_command"),
               "initial_delta_d_command": _per_motion(result, "initial", "delta_d_command"),
               "chosen_iteration": {m.motion: m.chosen_iteration for m in result.motions},
               "iterations": config.learner.iterations}
    balanced = {k: _per_motion(result, "balanced", k)
                for k in ("fell", "zmp_inside_fraction", "delta_d", "delta_d_command",
                          "delta_zmp")}
    direct = {k: _per_motion(result, "direct", k) for k in ("fell", "zmp_inside_fraction")}
    targets = {
        "balanced_never_falls_zmp_always_inside": all(
            not balanced["fell"][m] and balanced["zmp_inside_fraction"][m] == 1.0
            for m in config.motions),
        "direct_fails_on_some_motion": any(
            direct["fell"][m] or direct["zmp_inside_fraction"][m] < 1.0 for m in config.motions),
        "learning_delta_d_down_30pct": all(
            learned["delta_d"][m] <= 0.7 * learned["initial_delta_d"][m] for m in config.motions),
        "learning_delta_zmp_not_up": all(
            learned["delta_zmp"][m] <= learned["initial_delta_zmp"][m] for m in config.motions),
        "waving_delta_zmp_down_30pct": all(
            learned["delta_zmp"][m] <= 0.7 * learned["initial_delta_zmp"][m]
            for m in config.motions if m.startswith("waving")),
        "controller_step_le_1ms": result.controller_step_us <= 1000.0,
    }
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "humanoid.json").write_text(json.dumps(result.to_dict()))
        plot_humanoid(result, args.out)
    print(json.dumps({"bench": "humanoid", "motions": list(config.motions), "direct": direct,
                      "balanced": balanced, "learned": learned,
                      "controller_step_us": result.controller_step_us,
                      "controller_step_p99_us": result.controller_step_p99_us,
                      "controller_step_max_us": result.controller_step_max_us,
                      "targets": targets, "quick": args.quick, "seed": args.seed}))


if __name__ == "__main__":
    main()
