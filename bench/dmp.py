"""Benchmark: DMP fit / integrate / RMSE vs movement_primitives and pydmps; batch; AL-DMP.

Run: python bench/dmp.py [--quick] [--plots DIR]. Last line: one JSON object (issue 02).

AL-DMP (issue 17): ``aldmp_duration_error`` is the reproduction's duration over the
demonstration's, minus 1, on the benchmark path (``aldmp_duration_error_max`` the worst |error|
over it and 4 more paths, 10 without --quick); ``aldmp_plain`` the same for the plain least
squares (46) without the duration constraint, measured in the same run.

Protocol (bench/protocol.py): the benchmark path (seed 0) is the one the AL-DMP's duration fit
was developed on, so it is the tuning seed: the timings and the peers' comparison run on it
(a timing is not tuned). Evaluation seeds 1-10 (--quick: the first four) are other random paths;
the headline figures are over them (``<name>_mean``, ``_ci95``, ``_per_seed``):
``aldmp_duration_error`` and ``aldmp_plain_duration_error`` (signed), ``dmp_rmse_over_range``.

fit_ms is a cold fit: nothing is cached between fits (basis, banded design and Cholesky are
computed from scratch every call). --plots DIR writes the Fig. 4 / Fig. 5 equivalents
(dmp.png, aldmp.png) for the benchmark trajectory.
"""

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.trajectory import ALDMP, DMP, arc_length  # noqa: E402

D, N, T, TAU, K = 7, 50, 1000, 3.0, 64


import protocol  # noqa: E402  (bench/protocol.py, beside this script)

PROTOCOL = protocol.Protocol("dmp", tuning_seeds=(0,), eval_seeds=tuple(range(1, 11)), quick=4)


def quintic(p0, v0, p1, v1, u, h):
    """Quintic with positions/velocities at the ends, zero end accelerations; u in [0, 1]."""
    a0, a1 = p0, v0 * h
    c = np.array([[1, 1, 1], [3, 4, 5], [6, 12, 20]], float)
    rhs = np.stack([p1 - a0 - a1, v1 * h - a1, np.zeros_like(p0)])
    a3, a4, a5 = np.linalg.solve(c, rhs)
    return a0 + a1 * u + a3 * u**3 + a4 * u**4 + a5 * u**5


def trajectory(rng):
    """Minimum-jerk-like quintic segments through 5 random via points, rest to rest."""
    n_via = 6
    vias = np.cumsum(rng.normal(0, 0.5, size=(n_via, D)), axis=0)
    knots = np.linspace(0, TAU, n_via)
    vel = np.zeros_like(vias)
    vel[1:-1] = (vias[2:] - vias[:-2]) / (knots[2:] - knots[:-2])[:, None]
    t = np.linspace(0, TAU, T)
    y = np.empty((T, D))
    for i in range(n_via - 1):
        h = knots[i + 1] - knots[i]
        m = (t >= knots[i]) & (t <= knots[i + 1])
        u = ((t[m] - knots[i]) / h)[:, None]
        y[m] = quintic(vias[i], vel[i], vias[i + 1], vel[i + 1], u, h)
    return t, y


def median_ms(fn, repeats):
    out, times = None, []
    for _ in range(repeats):
        s = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - s)
    return 1e3 * float(np.median(times)), out


def rmse(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2)))


def bench_apprentice(t, y, reps):
    dt = t[1] - t[0]
    fit_ms, dmp = median_ms(lambda: DMP.fit(t, y, N), reps)
    int_ms, r = median_ms(lambda: dmp.rollout(dt, TAU), reps)
    w = dmp.weights + np.random.default_rng(1).normal(0, 1.0, size=(K, D, N)) * np.abs(
        dmp.weights).mean()
    batch_ms, rb = median_ms(lambda: dmp.rollout(dt, TAU, weights=w), max(3, reps // 3))
    lin = dmp.linear_map(dt, TAU)
    warm_ms, _ = median_ms(lambda: lin.apply(w), max(3, reps // 3))
    return {"fit_ms": fit_ms, "integrate_ms": int_ms, "rmse": rmse(r.position[0], y),
            "batch64_integrate_ms": batch_ms, "batch64_linear_map_ms": warm_ms,
            "batch_finite": bool(np.all(np.isfinite(rb.position)))}


def bench_movement_primitives(t, y, reps):
    from movement_primitives.dmp import DMP as MPDMP

    dt = t[1] - t[0]

    def fit():
        d = MPDMP(n_dims=D, execution_time=TAU, dt=dt, n_weights_per_dim=N)
        d.imitate(t, y)
        d.configure(start_y=y[0], goal_y=y[-1])
        return d

    fit_ms, d = median_ms(fit, reps)
    int_ms, (_, yy) = median_ms(lambda: d.open_loop(), reps)
    return {"fit_ms": fit_ms, "integrate_ms": int_ms, "rmse": rmse(yy[:T], y)}


def bench_pydmps(t, y, reps):
    from pydmps.dmp_discrete import DMPs_discrete

    def fit():
        d = DMPs_discrete(n_dmps=D, n_bfs=N, dt=1.0 / T)
        d.imitate_path(y.T.copy())
        return d

    fit_ms, d = median_ms(fit, reps)
    int_ms, (yy, _, _) = median_ms(lambda: d.rollout(), reps)
    # pydmps runs on its own normalised clock: step k is phase k / T of the movement
    ref = np.stack([np.interp(np.arange(len(yy)) / T, np.linspace(0, 1, T), y[:, j])
                    for j in range(D)], 1)
    return {"fit_ms": fit_ms, "integrate_ms": int_ms, "rmse": rmse(yy, ref)}


def bench_aldmp(t, y, reps):
    dt = t[1] - t[0]
    fit_ms, m = median_ms(lambda: ALDMP.fit(t, y, N), reps)
    int_ms, r = median_ms(lambda: m.rollout(dt), reps)
    n = min(T, r.position.shape[1])
    _, sigma, length = arc_length(t, y)
    path = m.path(4001)[0]
    ref = np.stack([np.interp(np.linspace(0, 1, 4001), sigma, y[:, j]) for j in range(D)], 1)
    rng = np.random.default_rng(2)
    v = m.speed_weights + rng.normal(0, 0.5, size=(8, m.speed_basis.n))
    rv = m.rollout(dt, weights=None, speed_weights=v)
    dense = m.rollout(dt / 20).position[0]
    from scipy.spatial import cKDTree

    tree = cKDTree(dense)
    worst = 0.0
    for k in range(8):
        pts = rv.position[k, rv.t <= rv.duration[k]]
        worst = max(worst, float(tree.query(pts)[0].max()))
    plain_ms, plain = median_ms(lambda: ALDMP.fit(t, y, N, match_duration=False), reps)
    rp = plain.rollout(dt)
    n_plain = min(T, rp.position.shape[1])
    return {"fit_ms": fit_ms, "integrate_ms": int_ms, "rmse_time": rmse(r.position[0, :n], y[:n]),
            "path_error_max": float(np.abs(path - ref).max()), "length": length,
            "duration": float(r.duration[0]), "demo_duration": float(t[-1]),
            "duration_error": float(r.duration[0] / t[-1] - 1.0),
            "path_invariance": worst / length,
            "plain": {"fit_ms": plain_ms, "duration_error": float(rp.duration[0] / t[-1] - 1.0),
                      "rmse_time": rmse(rp.position[0, :n_plain], y[:n_plain])}}


def aldmp_duration_errors(seeds):
    """Relative duration error of the reproduction (rollout) on more benchmark-like paths.

    Returns (matched, plain): per seed, duration / demonstration's - 1, for the fit with the
    duration constraint and for the plain least squares (46).
    """
    out: dict[str, list[float]] = {"matched": [], "plain": [], "dmp_rmse": []}
    for seed in seeds:
        t, y = trajectory(np.random.default_rng(seed))
        for key, match in (("matched", True), ("plain", False)):
            m = ALDMP.fit(t, y, N, match_duration=match)
            out[key].append(float(m.rollout(t[1] - t[0]).duration[0] / t[-1] - 1.0))
        r = DMP.fit(t, y, N).rollout(t[1] - t[0], TAU)
        out["dmp_rmse"].append(rmse(r.position[0], y) / float(np.ptp(y, axis=0).max()))
    return out


def main():
    ap = argparse.ArgumentParser()
    protocol.add_seed_arguments(ap, PROTOCOL)
    ap.add_argument("--plots", type=Path, default=None, metavar="DIR")
    args = ap.parse_args()
    seeds = PROTOCOL.seeds(args)
    reps = 5 if args.quick else 21
    t, y = trajectory(np.random.default_rng(0))
    rng_y = float(np.ptp(y, axis=0).max())
    ours = bench_apprentice(t, y, reps)
    mp = bench_movement_primitives(t, y, reps)
    pd = bench_pydmps(t, y, reps)
    al = bench_aldmp(t, y, max(3, reps // 2))
    more = aldmp_duration_errors(seeds)
    print(f"trajectory: {D} DOF, {T} samples over {TAU} s, {N} basis functions, range {rng_y:.3f}")
    print(f"{'library':22s} {'fit ms':>9s} {'integrate ms':>13s} {'rmse':>11s} {'rmse/range':>11s}")
    for name, r in (("apprentice", ours), ("movement_primitives", mp), ("pydmps", pd)):
        print(f"{name:22s} {r['fit_ms']:9.3f} {r['integrate_ms']:13.3f} {r['rmse']:11.3e} "
              f"{r['rmse'] / rng_y:11.3e}")
    print(f"apprentice batch of {K}: {ours['batch64_integrate_ms']:.3f} ms "
          f"({ours['batch64_integrate_ms'] / ours['integrate_ms']:.2f}x one integration); "
          f"via the cached linear map: {ours['batch64_linear_map_ms']:.3f} ms")
    print(f"speed-ups vs movement_primitives: fit {mp['fit_ms'] / ours['fit_ms']:.1f}x "
          f"(target 20x), integrate {mp['integrate_ms'] / ours['integrate_ms']:.1f}x (target 3x)")
    print(f"AL-DMP: fit {al['fit_ms']:.3f} ms, integrate {al['integrate_ms']:.3f} ms, "
          f"path error max {al['path_error_max']:.2e} (length {al['length']:.3f}), "
          f"rmse in time {al['rmse_time']:.3e}, duration {al['duration']:.3f} s "
          f"(demo {al['demo_duration']:.3f} s), path invariance {al['path_invariance']:.2e}")
    print(f"AL-DMP duration error: {al['duration_error']:+.2e} with the duration constraint, "
          f"{al['plain']['duration_error']:+.2e} with the plain least squares (46) "
          f"(rmse in time {al['plain']['rmse_time']:.3e}, fit {al['plain']['fit_ms']:.3f} ms); "
          f"on {len(more['matched'])} more paths worst |error| "
          f"{max(map(abs, more['matched'])):.2e} vs plain {max(map(abs, more['plain'])):.2e}")
    out = {"bench": "dmp", **PROTOCOL.fields(seeds, args.quick),
           **protocol.headline("aldmp_duration_error", dict(zip(seeds, more["matched"],
                                                                 strict=True))),
           **protocol.headline("aldmp_plain_duration_error", dict(zip(seeds, more["plain"],
                                                                       strict=True))),
           **protocol.headline("dmp_rmse_over_range", dict(zip(seeds, more["dmp_rmse"],
                                                                strict=True))),
           "fit_ms": ours["fit_ms"], "integrate_ms": ours["integrate_ms"],
           "rmse": ours["rmse"], "rmse_over_range": ours["rmse"] / rng_y,
           "batch64_integrate_ms": ours["batch64_integrate_ms"],
           "batch64_linear_map_ms": ours["batch64_linear_map_ms"],
           "aldmp_rmse": al["rmse_time"], "aldmp_path_error": al["path_error_max"],
           "aldmp_path_invariance": al["path_invariance"],
           "aldmp_duration_error": al["duration_error"],
           "aldmp_duration_error_max": max(map(abs, more["matched"] + [al["duration_error"]])),
           "aldmp_fit_ms": al["fit_ms"],
           "aldmp_plain": {**al["plain"], "duration_error_max": max(
               map(abs, more["plain"] + [al["plain"]["duration_error"]]))},
           "peers": {"movement_primitives": mp, "pydmps": pd}}
    if args.plots is not None:
        from core.trajectory.plots import plot_aldmp, plot_dmp

        args.plots.mkdir(parents=True, exist_ok=True)
        print("plots:", plot_dmp(DMP.fit(t, y, N), t, y, args.plots / "dmp.png"),
              plot_aldmp(ALDMP.fit(t, y, N), t, y, args.plots / "aldmp.png"))
    print(json.dumps(out))


if __name__ == "__main__":
    main()
