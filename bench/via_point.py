"""Benchmark: the via-point task (thesis Sec. 4.3), plain PI2 vs directed exploration.

Runs ``series`` learning series per method (15; --quick: 3) with the experiment's defaults and
reports final costs, the rollouts each method needs to reach the threshold (twice plain PI2's
final mean cost), the speed-up, the via-point distance after learning, and the wall time.
Targets: speed-up >= 5, via-point distance <= 5 mm, all 30 series in <= 120 s.
"""

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from core.config import make_config  # noqa: E402
from core.experiments.via_point import (  # noqa: E402
    ViaPointConfig,
    plot_via_point,
    rollouts_to_reach,
    run_via_point,
)
from core.learning import mean_switch_iteration  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 series per method instead of 15")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--plots", type=Path, default=None, help="folder for the PNG figures")
    args = parser.parse_args()
    config = make_config(ViaPointConfig, {"seed": args.seed, "series": 3 if args.quick else 15})
    start = time.perf_counter()
    result = run_via_point(config)
    wall = time.perf_counter() - start
    pi2, directed = result.method("pi2"), result.method("directed")
    threshold = 2.0 * float(np.mean(pi2.policy_cost[:, -1]))
    reach = {c.method: rollouts_to_reach(c, threshold) for c in (pi2, directed)}

    def mean_reach(name: str) -> float | None:
        r = reach[name]
        return float(np.mean(r)) if np.all(np.isfinite(r)) else None

    pi2_reach, directed_reach = mean_reach("pi2"), mean_reach("directed")
    speedup = None
    if pi2_reach is not None and directed_reach is not None:
        speedup = pi2_reach / directed_reach
    distance_mm = float(np.mean(directed.via_distance) * 1e3)

    print(f"via-point: {config.series} series x {config.learner.iterations} iterations per "
          f"method, {config.learner.rollouts_per_iteration} trials per random iteration, "
          f"seed {config.seed}")
    print(f"threshold = 2 x PI2 final mean cost = {threshold:.4g}")
    print(f"{'method':<10}{'final cost':>14}{'std':>12}{'rollouts->thr':>15}{'reached':>9}"
          f"{'via mm mean':>13}{'via mm max':>12}{'switch it':>11}")
    for c in (pi2, directed):
        final = c.policy_cost[:, -1]
        mean_switch = mean_switch_iteration(c.switch_iteration)
        switch = f"{mean_switch:.1f}" if c.method == "directed" and mean_switch is not None else "-"
        r = reach[c.method]
        print(f"{c.method:<10}{np.mean(final):>14.4g}{np.std(final):>12.3g}"
              f"{np.nanmean(r) if np.any(np.isfinite(r)) else float('nan'):>15.1f}"
              f"{int(np.sum(np.isfinite(r))):>5}/{len(r):<3}"
              f"{np.mean(c.via_distance) * 1e3:>13.2f}{np.max(c.via_distance) * 1e3:>12.2f}"
              f"{switch:>11}")
    targets = {
        "speedup_ge_5": speedup is not None and speedup >= 5.0,
        "viapoint_le_5mm": distance_mm <= 5.0,
        "wall_le_120s": wall <= 120.0,
    }
    speed_txt = f"{speedup:.1f}" if speedup is not None else "n/a"
    print(f"speed-up in rollouts: {speed_txt}   wall: {wall:.1f} s   targets: {targets}")
    if args.plots is not None:
        for p in plot_via_point(result, args.plots):
            print(f"wrote {p}")
    out = {
        "bench": "via_point",
        "series": config.series,
        "iterations": config.learner.iterations,
        "threshold": threshold,
        "pi2": {
            "final_cost_mean": float(np.mean(pi2.policy_cost[:, -1])),
            "final_cost_std": float(np.std(pi2.policy_cost[:, -1])),
            "rollouts_to_threshold": mean_reach("pi2"),
        },
        "directed": {
            "final_cost_mean": float(np.mean(directed.policy_cost[:, -1])),
            "final_cost_std": float(np.std(directed.policy_cost[:, -1])),
            "rollouts_to_threshold": mean_reach("directed"),
            "switch_iteration_mean": mean_switch_iteration(directed.switch_iteration),
            "switched_series": sum(s is not None for s in directed.switch_iteration),
        },
        "speedup_rollouts": speedup,
        "viapoint_distance_mm": distance_mm,
        "wall_s": wall,
        "targets_met": targets,
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
