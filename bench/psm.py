"""Benchmark of the semantic level: exact cross-validation, subsequence scoring, KDE vs binned PSM.

Run: python bench/psm.py [--quick] [--seeds S ...] [--plots DIR] [--recordings DIR]

1. Cross-task averaging (4.1.2) at n = 20 other examples, k = 15 (C(20, 15) = 15504 training
   sets), for the 21 recordings of one action (each scored against the other 20): the closed
   form (hypergeometric expectation; ``cv_exact_ms`` is the leave-one-out batch call, cold:
   the cached pmf tables are cleared before every timed call; one call per recording is also
   shown) against enumeration. Enumeration is timed two ways:
   "thesis-style" trains all 15504 PSMs with the library's functions and scores each
   (``expected_log_likelihood_enumerated``), and "vectorised" builds all 15504 count vectors
   with one numpy gather. The full run enumerates all 21 recordings; --quick enumerates 2 and
   extrapolates linearly to 21 (stated in the table). The JSON's cv_enumeration_ms and
   cv_speedup use the thesis-style enumeration; the vectorised figures are printed beside it.
2. Scoring every subsequence of T = 600 samples with lengths 10..300 (129,786 windows) under a
   10-state PSM: vectorised against the naive loop (full in the full run; a measured share of
   the lengths, extrapolated by window count, with --quick).
3. KDE PSM against the binned PSM on the same synthetic data: five tasks x three actions with
   the thesis's counts (20, 23, 21, 20, 12), events from jittered "real" events plus uniform
   noise, random durations; accuracy of nearest-model classification on random 3/4 - 1/4 splits.
4. PSM against the SEC classifier (the baseline of 2.1.1) on the embedded kitchen data set
   (``recordings/``, 96 recordings x 3 labelled action segments, 15 task/action classes): per
   split seed a seeded 3/4 - 1/4 split per class, the same test segments for both (paired).
   The PSM sees the segment's events, phased by the normalised arc length of the hand's path
   over the segment (the phase mapping 2.1.2.1.1 names for recordings with a trajectory; the
   path is interpolated at the frame times), with N_s = 25 and the default eps
   (``PSM_PHASE``, ``PSM_STATES``: chosen on the tuning split seeds 101-110, then frozen; see
   docs/experiments/psm.md). The previous configuration (uniform time scaling, Eq. (3),
   N_s = 10) is scored on the same splits beside it (``psm_uniform10_*``). The SEC classifier
   sees the segment's relation-table slice, de-noised with fixed settings (flicker under 3
   frames merged, static rows dropped; a slice where no row changes keeps its rows, one
   column). The evaluation protocol of issue 15 (``bench/protocol.py``) reports each accuracy
   and the paired difference PSM - SEC as the mean over the evaluation split seeds (11..20;
   ``--quick``: the first 3, and the first 6 recordings of each task; ``--seeds``: others,
   never a tuning seed; 1..10 are spent: they were evaluated before the phase and N_s changed)
   with a 95 % interval, and every split's value. The splits share their data, so the interval
   is over the choice of split, not over new data; the pooled discordant pairs and their sign
   test are printed too. Without the data set this part is skipped and its JSON fields are
   null. Also Fig. 16 on the kitchen data: every segment under every action's PSM (uniform
   phase, N_s = 10, as the closed form takes event sequences), exactly averaged over the
   training sets (``fig16_diagonal_share``: how often the segment's own action scores highest).

``--plots DIR`` writes the kitchen data's PSMs (``psm_<task>.png``, Fig. 9-15) and its Fig. 16
(``confusion.png``), and part 3's synthetic confusion (``synthetic_confusion.png``).
"""

from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import itertools  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench.protocol import Protocol, add_seed_arguments, headline  # noqa: E402
from core.figures import save_png  # noqa: E402
from core.io import list_recordings, load_recording  # noqa: E402
from core.models.frames import frame_positions  # noqa: E402
from core.semantic import (  # noqa: E402
    PSM,
    SECClassifier,
    SemanticEventChain,
    classify,
    confusion_figure,
    cross_task_likelihoods,
    denoise_relations,
    event_chain,
    expected_log_likelihood,
    expected_log_likelihood_enumerated,
    leave_one_out_log_likelihood,
    psm_bar_figure,
    score_subsequences,
    score_subsequences_naive,
    train_kde_psm,
    train_psm,
)
from core.semantic.cross_validation import _hypergeometric_log_tables  # noqa: E402

SEED = 20240601
N_STATES = 10
EPS = 0.01
RECORDINGS = Path(__file__).resolve().parents[1] / "recordings"
SEC_MIN_FRAMES = 3  # [frames] flicker merged by the SEC de-noising; fixed, not tuned
QUICK_PER_TASK = 6
PSM_STATES = 25  # N_s of part 4's PSM, chosen on the tuning split seeds
PSM_PHASE = "arc_length"  # part 4's phase mapping: the hand path's normalised arc length
SPLITS = Protocol("psm_vs_sec", tuning_seeds=tuple(range(101, 111)),
                  eval_seeds=tuple(range(11, 21)), quick=3)
"""The split seeds of the PSM-vs-SEC comparison: PSM_STATES and PSM_PHASE were chosen on the
tuning seeds 101-110; 11-20 evaluate them (1-10 are spent, docs/experiments/psm.md)."""


def _best_ms(fn, repeats: int) -> tuple[float, object]:
    best, out = math.inf, None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best * 1e3, out


def _vectorised_enumeration(pool: np.ndarray, k: int, test: np.ndarray) -> np.ndarray:
    combos = np.array(list(itertools.combinations(range(pool.shape[0]), k)))
    counts = pool[combos].sum(axis=1)  # (C, N_s)
    p = np.clip(counts / k, EPS, 1 - EPS)
    l1, l0 = np.log(p), np.log1p(-p)
    return (test @ (l1 - l0).T + l0.sum(axis=1)).mean(axis=1)


def bench_cross_validation(rng: np.random.Generator, quick: bool) -> dict[str, float]:
    n_rec, k = 21, 15
    p_true = rng.uniform(0.05, 0.9, N_STATES)
    obs = (rng.random((n_rec, N_STATES)) < p_true).astype(np.uint8)
    pools = [np.delete(obs, r, axis=0) for r in range(n_rec)]

    def closed():
        _hypergeometric_log_tables.cache_clear()  # time the table build too: a cold start
        return leave_one_out_log_likelihood(obs, k, EPS)

    def closed_per_recording():
        _hypergeometric_log_tables.cache_clear()
        return np.concatenate(
            [expected_log_likelihood(pools[r], k, obs[r : r + 1], EPS) for r in range(n_rec)]
        )

    exact_ms, exact = _best_ms(closed, 20)
    per_rec_ms, per_rec = _best_ms(closed_per_recording, 20)
    n_enum = 2 if quick else n_rec
    t0 = time.perf_counter()
    enum = np.concatenate([
        expected_log_likelihood_enumerated(pools[r], k, obs[r : r + 1], EPS) for r in range(n_enum)
    ])
    enum_ms = (time.perf_counter() - t0) * 1e3 * n_rec / n_enum

    def vectorised():
        return np.concatenate(
            [_vectorised_enumeration(pools[r], k, obs[r : r + 1]) for r in range(n_rec)]
        )

    vec_ms, vec = _best_ms(vectorised, 1 if quick else 3)
    diff = max(float(np.max(np.abs(exact[:n_enum] - enum))), float(np.max(np.abs(exact - vec))),
               float(np.max(np.abs(exact - per_rec))))
    print(f"\nCross-task averaging, n = 20, k = 15, {math.comb(20, 15)} training sets per "
          f"recording, {n_rec} recordings")
    print(f"  {'method':<34}{'time [ms]':>12}{'speed-up':>10}")
    print(f"  {'closed form, leave-one-out batch':<34}{exact_ms:>12.3f}{'1':>10}")
    print(f"  {'closed form, one call per record':<34}{per_rec_ms:>12.3f}"
          f"{per_rec_ms / exact_ms:>10.2f}")
    how = "full" if n_enum == n_rec else f"{n_enum}/{n_rec} measured, extrapolated"
    print(f"  {'enumeration, train all PSMs':<34}{enum_ms:>12.1f}{enum_ms / exact_ms:>10.0f}"
          f"  ({how})")
    print(f"  {'enumeration, vectorised numpy':<34}{vec_ms:>12.1f}{vec_ms / exact_ms:>10.0f}"
          "  (full)")
    print(f"  max |closed form - enumeration| = {diff:.2e} nats")
    return {
        "cv_exact_ms": exact_ms,
        "cv_enumeration_ms": enum_ms,
        "cv_max_abs_diff": diff,
        "cv_speedup": enum_ms / exact_ms,
        "cv_exact_per_recording_ms": per_rec_ms,
        "cv_enumeration_vectorised_ms": vec_ms,
        "cv_speedup_vs_vectorised": vec_ms / exact_ms,
        "cv_enumeration_measured_fraction": n_enum / n_rec,
    }


def bench_subsequences(rng: np.random.Generator, quick: bool) -> dict[str, float]:
    psm = PSM(rng.integers(0, 16, N_STATES), 15, EPS)
    events = (rng.random(600) < 0.06).astype(np.uint8)
    fast_ms, fast = _best_ms(lambda: score_subsequences(psm, events, 10, 300), 7)
    hi = 40 if quick else 300
    t0 = time.perf_counter()
    slow = score_subsequences_naive(psm, events, 10, hi)
    measured = (time.perf_counter() - t0) * 1e3
    naive_ms = measured * len(fast) / len(slow)
    m = len(slow)
    diff = float(np.max(np.abs(fast.scores[:m] - slow.scores)))
    same = bool(np.array_equal(fast.starts[:m], slow.starts) and np.array_equal(fast.ends[:m],
                                                                                slow.ends))
    print(f"\nAll subsequences of T = 600, lengths 10..300: {len(fast)} windows, N_s = {N_STATES}")
    print(f"  vectorised  {fast_ms:10.2f} ms")
    how = "full" if m == len(fast) else f"{m} windows measured, extrapolated"
    print(f"  naive loop  {naive_ms:10.1f} ms  ({how}); equal windows: {same}, "
          f"max |diff| = {diff:.1e}")
    return {"subseq_T600_ms": fast_ms, "subseq_naive_ms": naive_ms, "subseq_max_abs_diff": diff}


TASKS = {"milk": 20, "cereal": 23, "box": 21, "bottle": 20, "peg": 12}
PHASES = ("grasp", "main", "withdraw")


def _action_profiles(rng: np.random.Generator) -> dict[str, dict]:
    """Per action: phases of its 'real' events, detection probability, noise rate."""
    out = {}
    for task in TASKS:
        for a in PHASES:
            n_real = int(rng.integers(1, 4)) if a != "main" else int(rng.integers(3, 7))
            out[f"{task}/{a}"] = {
                "centres": np.sort(rng.uniform(0.05, 0.95, n_real)),
                "noise": float(rng.uniform(0.5, 3.0)) * (2.0 if task == "peg" else 1.0),
            }
    return out


def _demo(profile: dict, rng: np.random.Generator) -> np.ndarray:
    n = int(rng.integers(40, 200))
    phases = [c + rng.normal(0, 0.03) for c in profile["centres"] if rng.random() < 0.85]
    phases += list(rng.uniform(0, 1, rng.poisson(profile["noise"])))
    events = np.zeros(n, dtype=np.uint8)
    idx = np.clip(np.round(np.clip(phases, 0, 1) * (n - 1)).astype(int), 0, n - 1)
    events[idx] = 1
    return events


def bench_kde(rng: np.random.Generator, quick: bool, plots: Path | None) -> dict[str, float]:
    profiles = _action_profiles(rng)
    data = {a: [_demo(p, rng) for _ in range(TASKS[a.split("/")[0]])] for a, p in
            profiles.items()}
    splits = 3 if quick else 10
    acc = {"binned": [], "kde": []}
    for _ in range(splits):
        train, test = {}, []
        for a, seqs in data.items():
            order = rng.permutation(len(seqs))
            cut = round(0.75 * len(seqs))
            train[a] = [seqs[i] for i in order[:cut]]
            test += [(a, seqs[i]) for i in order[cut:]]
        models = {
            "binned": {a: train_psm(s, N_STATES, EPS) for a, s in train.items()},
            "kde": {a: train_kde_psm(s, bandwidth=0.04) for a, s in train.items()},
        }
        for kind, ms in models.items():
            acc[kind].append(np.mean([classify(ms, seq).label == a for a, seq in test]))
    print(f"\nKDE PSM vs binned PSM: 15 actions, {sum(TASKS.values()) * 3} recordings, "
          f"{splits} random 3/4-1/4 splits (chance {1 / 15:.3f})")
    for kind in acc:
        print(f"  {kind:<8} accuracy {np.mean(acc[kind]):.3f} +- {np.std(acc[kind]):.3f}")
    if plots is not None:
        plots.mkdir(parents=True, exist_ok=True)
        result = cross_task_likelihoods(data, N_STATES, EPS)
        save_png(confusion_figure(result, "synthetic events: mean log-likelihood"),
                 plots / "synthetic_confusion.png")
        print(f"  synthetic confusion written to {plots}")
    return {"kde_accuracy": float(np.mean(acc["kde"])),
            "binned_accuracy": float(np.mean(acc["binned"]))}


def _segment_chain(relations: np.ndarray, pairs: np.ndarray) -> SemanticEventChain:
    """The de-noised SEC of one segment's relation slice (static rows kept if all are)."""
    r, p = denoise_relations(relations, pairs, SEC_MIN_FRAMES)
    return event_chain(r, p) if r.shape[1] > 0 else event_chain(relations, pairs)


Segment = tuple[np.ndarray, np.ndarray, SemanticEventChain]
"""(events (T,), the hand path (T, D) at the frame times, its SEC) of one labelled segment."""


def _kitchen_segments(root: Path, quick: bool) -> tuple[dict[str, list[Segment]], int]:
    """Per class "task/action": every labelled segment, in recording order; and the recordings.

    Recordings without events, relations, labels or a trajectory (the PSM's phase) are left out.
    """
    data: dict[str, list[Segment]] = {}
    per_task: dict[str, int] = {}
    for path in list_recordings(root):
        rec = load_recording(path, validate=False)
        if rec.events is None or rec.relations is None or not rec.labels or rec.t is None:
            continue
        if quick and per_task.get(rec.task, 0) >= QUICK_PER_TASK:
            continue
        per_task[rec.task] = per_task.get(rec.task, 0) + 1
        for seg in rec.labels:
            rel = rec.relations[seg.start : seg.end]
            data.setdefault(f"{rec.task}/{seg.action}", []).append(
                (rec.events[seg.start : seg.end], frame_positions(rec, seg.start, seg.end),
                 _segment_chain(rel, rec.pairs)))
    return data, sum(per_task.values())


def _split(
    data: dict[str, list[Segment]], rng: np.random.Generator
) -> tuple[dict[str, list[Segment]], list[tuple[str, Segment]]]:
    """Per class a seeded 3/4 - 1/4 split (at least one example on each side)."""
    train, test = {}, []
    for a, items in data.items():
        order = rng.permutation(len(items))
        cut = min(max(round(0.75 * len(items)), 1), len(items) - 1)
        train[a] = [items[i] for i in order[:cut]]
        test += [(a, items[i]) for i in order[cut:]]
    return train, test


def _sign_test(a: int, b: int) -> float:
    """Exact two-sided sign test of a against b discordant pairs (McNemar's exact test)."""
    n = a + b
    tail = sum(math.comb(n, k) for k in range(min(a, b) + 1)) / 2**n
    return min(1.0, 2 * tail)


_NO_DATA = {"psm_accuracy_mean": None, "sec_accuracy_mean": None, "n_test": None,
            "classes": None}


def _psm_right(train: dict[str, list[Segment]], test: list[tuple[str, Segment]],
               n_states: int, phased: bool) -> np.ndarray:
    """Whether the PSMs (N_s = n_states; arc-length phase if ``phased``, else uniform) label
    each test segment right (the product's phase mapping: :func:`train_psm`'s ``phase``)."""
    phase = "arc_length" if phased else "uniform"
    psms = {a: train_psm([e for e, _, _ in items], n_states, EPS, phase=phase,
                         paths=[y for _, y, _ in items])
            for a, items in train.items()}
    return np.array([classify(psms, e, path=y).label == a for a, (e, y, _) in test])


SplitResult = tuple[np.ndarray, np.ndarray, np.ndarray, float, float, np.ndarray]


def _one_split(data: dict[str, list[Segment]], seed: int) -> SplitResult:
    """Both classifiers on one split: (labels, PSM right, SEC right, PSM s, SEC s, uniform
    N_s = 10 PSM right)."""
    train, test = _split(data, np.random.default_rng([SEED, 4, seed]))
    sec = SECClassifier({a: [c for _, _, c in items] for a, items in train.items()})
    t0 = time.perf_counter()
    psm_ok = _psm_right(train, test, PSM_STATES, PSM_PHASE == "arc_length")
    t1 = time.perf_counter()
    sec_ok = np.array([sec.classify(c) == a for a, (_, _, c) in test])
    t2 = time.perf_counter()
    old_ok = _psm_right(train, test, N_STATES, False)
    return np.array([a for a, _ in test]), psm_ok, sec_ok, t1 - t0, t2 - t1, old_ok


def _fig16(data: dict[str, list[Segment]], plots: Path | None) -> dict[str, float]:
    """Fig. 16 on the kitchen data: every segment under every action's PSM (exact averaging).

    Returns the share of segments whose own action's model gives the highest mean L*; with
    ``plots``, writes confusion.png and psm_<task>.png (each task's three actions, Fig. 9-15).
    """
    events = {a: [e for e, _, _ in items] for a, items in data.items()}
    result = cross_task_likelihoods(events, N_STATES, EPS)
    best = np.array(result.actions)[np.argmax(result.matrix, axis=1)]
    share = float(np.mean(best == np.array(result.row_actions)))
    if plots is not None:
        plots.mkdir(parents=True, exist_ok=True)
        save_png(confusion_figure(result, "kitchen data: mean log-likelihood (Fig. 16 layout)"),
                 plots / "confusion.png")
        for task in dict.fromkeys(a.split("/")[0] for a in events):
            ms = {a.split("/")[1]: train_psm(events[a], N_STATES, EPS) for a in events
                  if a.startswith(f"{task}/")}
            save_png(psm_bar_figure(ms, title=task), plots / f"psm_{task}.png")
        print(f"  kitchen PSM and confusion figures written to {plots}")
    print(f"  Fig. 16 on the kitchen data: the own action's model scores highest for "
          f"{share:.3f} of the segments (chance {1 / len(events):.3f})")
    return {"fig16_diagonal_share": round(share, 6)}


def _interval(ci: list[float] | None) -> str:
    """A 95 % interval as "[low, high]" to 3 decimals ("n/a" for fewer than 2 splits)."""
    return "n/a" if ci is None else f"[{ci[0]:.3f}, {ci[1]:.3f}]"


def bench_psm_vs_sec(quick: bool, root: Path,
                     seeds: tuple[int, ...] | None = None,
                     plots: Path | None = None) -> dict[str, dict]:
    """PSM (events, arc-length phase) against the SEC classifier (relation slices), paired."""
    seeds = seeds or (SPLITS.eval_seeds[: SPLITS.quick] if quick else SPLITS.eval_seeds)
    segments, n_rec = _kitchen_segments(root, quick)
    data = {a: v for a, v in segments.items() if len(v) >= 2}
    if not data:
        print(f"\nPSM vs SEC: no labelled recordings with relations and a trajectory under {root}: "
              "skipped (build them with `apprentice generate kitchen`)")
        return {"psm_vs_sec": dict(_NO_DATA)}
    rows = {s: _one_split(data, s) for s in seeds}
    print(f"\nPSM vs SEC classifier: kitchen data set {root}, {n_rec} recordings, {len(data)} "
          f"classes, a seeded 3/4-1/4 split per class for each of the split seeds {list(seeds)}, "
          f"the same test segments for both (chance {1 / len(data):.3f}); PSM: N_s = "
          f"{PSM_STATES}, phase {PSM_PHASE}, eps {EPS}; 'unif10': uniform phase, N_s = {N_STATES}")
    print(f"  {'split':>5}{'test':>6}{'PSM':>8}{'SEC':>8}{'PSM-SEC':>9}{'only PSM':>10}"
          f"{'only SEC':>10}{'PSM s':>7}{'SEC s':>7}{'unif10':>8}")
    acc: dict[str, dict[int, float]] = {"psm_accuracy": {}, "sec_accuracy": {},
                                        "psm_minus_sec": {}, "psm_uniform10_accuracy": {}}
    only = np.zeros(2, int)
    for s, (_, p, c, tp, tc, u) in rows.items():
        acc["psm_accuracy"][s] = round(float(p.mean()), 6)
        acc["sec_accuracy"][s] = round(float(c.mean()), 6)
        acc["psm_minus_sec"][s] = round(float(p.mean() - c.mean()), 6)
        acc["psm_uniform10_accuracy"][s] = round(float(u.mean()), 6)
        only += [int(np.sum(p & ~c)), int(np.sum(c & ~p))]
        print(f"  {s:>5}{len(p):>6}{p.mean():>8.3f}{c.mean():>8.3f}{p.mean() - c.mean():>+9.3f}"
              f"{int(np.sum(p & ~c)):>10}{int(np.sum(c & ~p)):>10}{tp:>7.2f}{tc:>7.2f}"
              f"{u.mean():>8.3f}")
    print(f"  per class, pooled over the {len(seeds)} splits: test segments, PSM, SEC, unif10")
    labels = np.concatenate([r[0] for r in rows.values()])
    right = [np.concatenate([r[i] for r in rows.values()]) for i in (1, 2, 5)]
    for a in data:
        m = labels == a
        print(f"    {a:<18}{int(m.sum()):>4}" + "".join(f"{r[m].mean():>8.2f}" for r in right))
    out: dict = {"n_test": len(rows[seeds[0]][1]), "classes": len(data),
                 "split_seeds": list(seeds), "tuning_seeds": list(SPLITS.tuning_seeds),
                 "recordings": n_rec, "data": str(root), "psm_states": PSM_STATES,
                 "psm_phase": PSM_PHASE, "eps": EPS, "only_psm_right": int(only[0]),
                 "only_sec_right": int(only[1]),
                 "sign_test_p_pooled": round(_sign_test(int(only[0]), int(only[1])), 6)}
    for name, values in acc.items():
        out.update(headline(name, values))
    out.update(_fig16(data, plots))
    print(f"  mean over splits [95 % interval]: PSM {out['psm_accuracy_mean']:.3f} "
          f"{_interval(out['psm_accuracy_ci95'])}, SEC {out['sec_accuracy_mean']:.3f} "
          f"{_interval(out['sec_accuracy_ci95'])}, PSM - SEC {out['psm_minus_sec_mean']:+.3f} "
          f"{_interval(out['psm_minus_sec_ci95'])}; pooled discordant pairs {only[0]} / {only[1]} "
          f"(sign test p = {out['sign_test_p_pooled']:.3f}, the splits overlap); "
          f"uniform N_s = {N_STATES} PSM {out['psm_uniform10_accuracy_mean']:.3f}")
    return {"psm_vs_sec": out}


def main() -> None:
    """Run the four parts and print the JSON line last."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_seed_arguments(parser, SPLITS)
    parser.add_argument("--plots", type=Path, default=None, help="write PNG figures here")
    parser.add_argument("--recordings", type=Path, default=RECORDINGS,
                        help="kitchen data set folder (part 4)")
    args = parser.parse_args()
    rng = np.random.default_rng(SEED)
    print(f"bench/psm.py  seed {SEED}  quick={args.quick}  OMP/OPENBLAS threads = 1")
    out = {"bench": "psm"}
    out.update(bench_cross_validation(rng, args.quick))
    out.update(bench_subsequences(rng, args.quick))
    out.update(bench_kde(rng, args.quick, args.plots))
    out.update(bench_psm_vs_sec(args.quick, args.recordings, SPLITS.seeds(args) if args.seeds
                                 else None, plots=args.plots))
    print(f"\ntargets: |diff| <= 1e-9: {out['cv_max_abs_diff'] <= 1e-9}; "
          f"speed-up >= 1000: {out['cv_speedup'] >= 1000}; "
          f"subsequences <= 50 ms: {out['subseq_T600_ms'] <= 50}")
    print(json.dumps({k: (float(f"{v:.6g}") if isinstance(v, float) else v)
                      for k, v in out.items()}))


if __name__ == "__main__":
    main()
