"""Benchmark: the via-point task (thesis Sec. 4.3), plain PI2 vs directed exploration.

Per evaluation seed: ``series`` learning series per method (15) with the experiment's defaults;
the rollouts each method needs to reach the threshold (twice plain PI2's final mean cost on that
seed), the speed-up in rollouts, the via-point distance after learning, and the wall time.

Protocol (bench/protocol.py): the learning defaults were chosen in a scan on 3 seeds (0-2 taken
as spent) and seed 3 serves a test, so tuning seeds 0-3; evaluation seeds 10-14 (--quick: the
first two, the same experiment). Headline figures (``<name>_mean``, ``_ci95``, ``_per_seed``):
``speedup_rollouts`` and ``viapoint_distance_mm``. Targets: speed-up >= 5 (mean over >= 5 seeds),
via-point distance <= 5 mm, the 30 series of a seed in <= 120 s.
"""

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import protocol  # noqa: E402  (bench/protocol.py, beside this script)

from core.config import make_config  # noqa: E402
from core.experiments.via_point import (  # noqa: E402
    ViaPointConfig,
    plot_via_point,
    rollouts_to_reach,
    run_via_point,
)
from core.learning import mean_switch_iteration  # noqa: E402

PROTOCOL = protocol.Protocol("via_point", tuning_seeds=(0, 1, 2, 3),
                             eval_seeds=(10, 11, 12, 13, 14), quick=2)


def run_seed(seed: int, plots: Path | None) -> dict:
    """Both methods on one seed: the per-seed figures and the printed table."""
    config = make_config(ViaPointConfig, {"seed": seed})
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

    print(f"via-point, seed {seed}: {config.series} series x {config.learner.iterations} "
          f"iterations per method, {config.learner.rollouts_per_iteration} trials per random "
          f"iteration; threshold = 2 x PI2 final mean cost = {threshold:.4g}")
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
    speed_txt = f"{speedup:.1f}" if speedup is not None else "n/a"
    print(f"speed-up in rollouts: {speed_txt}   wall: {wall:.1f} s")
    if plots is not None:
        for p in plot_via_point(result, plots / f"seed{seed}"):
            print(f"wrote {p}")
    return {
        "series": config.series, "iterations": config.learner.iterations,
        "threshold": threshold, "speedup": speedup, "distance_mm": distance_mm, "wall": wall,
        "pi2_final_cost": float(np.mean(pi2.policy_cost[:, -1])),
        "directed_final_cost": float(np.mean(directed.policy_cost[:, -1])),
        "pi2_reach": pi2_reach, "directed_reach": directed_reach,
        "switch_mean": mean_switch_iteration(directed.switch_iteration),
        "switched": sum(s is not None for s in directed.switch_iteration),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    protocol.add_seed_arguments(parser, PROTOCOL)
    parser.add_argument("--plots", type=Path, default=None, help="folder for the PNG figures")
    args = parser.parse_args()
    seeds = PROTOCOL.seeds(args)
    start = time.perf_counter()
    runs = {seed: run_seed(seed, args.plots) for seed in seeds}
    wall = time.perf_counter() - start
    speedup = protocol.headline("speedup_rollouts", {s: r["speedup"] for s, r in runs.items()})
    distance = protocol.headline("viapoint_distance_mm",
                                 {s: r["distance_mm"] for s, r in runs.items()})

    def per_seed(key: str) -> dict[str, object]:
        return {str(s): r[key] for s, r in runs.items()}

    mean_speedup = speedup["speedup_rollouts_mean"]
    targets = {
        "speedup_ge_5": mean_speedup is not None and mean_speedup >= 5.0
        and speedup["speedup_rollouts_n"] == len(seeds),
        "viapoint_le_5mm": bool(distance["viapoint_distance_mm_mean"] <= 5.0),
        "wall_per_seed_le_120s": all(r["wall"] <= 120.0 for r in runs.values()),
        "eval_seeds_ge_5": len(seeds) >= 5,
    }
    print(f"speed-up in rollouts over {len(seeds)} seeds: {mean_speedup} "
          f"(95 % interval {speedup['speedup_rollouts_ci95']})   wall {wall:.1f} s   "
          f"targets: {targets}")
    out = {
        "bench": "via_point",
        **PROTOCOL.fields(seeds, args.quick),
        "series": runs[seeds[0]]["series"],
        "iterations": runs[seeds[0]]["iterations"],
        **speedup,
        **distance,
        "threshold_per_seed": per_seed("threshold"),
        "pi2_final_cost_per_seed": per_seed("pi2_final_cost"),
        "directed_final_cost_per_seed": per_seed("directed_final_cost"),
        "pi2_rollouts_to_threshold_per_seed": per_seed("pi2_reach"),
        "directed_rollouts_to_threshold_per_seed": per_seed("directed_reach"),
        "switch_iteration_mean_per_seed": per_seed("switch_mean"),
        "switched_series_per_seed": per_seed("switched"),
        "wall_per_seed_s": per_seed("wall"),
        "wall_s": wall,
        "targets_met": targets,
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
