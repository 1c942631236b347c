"""Benchmark of hierarchical action extraction on the kitchen recordings (thesis 4.1.4).

Run: python bench/extraction.py [--quick] [--recordings DIR] [--plots DIR]

1. The kitchen experiment (core.experiments.kitchen) with its defaults: per task a seeded
   3/4 - 1/4 split, PSMs and PHMMs trained on the training recordings only, every action of
   every held-out recording extracted by the hierarchical method (PSM's 30 -> PHMM), PSM only
   and PHMM only (all windows); accuracy of Eq. (76) per task. Nothing is tuned on the
   held-out recordings: every setting is the config's default, fixed before this run.
   Timings are per (recording, action) extraction, wall clock, one thread, one call each
   (``hierarchical_ms``, ``phmm_only_ms``: the experiment's own means, noisy on a shared
   machine), and again best of 3 per (recording, action), the methods interleaved
   (``hierarchical_best_ms``, ``phmm_only_best_ms``, ``phmm_only_logspace_ms``), on the
   models the experiment used (its cross-validated S and c per task).
2. Scoring the 30 hypotheses with the PHMM (the same models): ours (the per-recording log
   emission matrix, then one batched log-space forward pass per distinct start) against
   hmmlearn's GaussianHMM.score called on each of the 30 windows (the same pi, A, Sigma and
   means mu_i(theta)); both give the plain log-likelihood (no final-state condition) and must
   agree.
3. PHMM only, three implementations of the same search (every window of allowed length, the
   same known theta, emission matrix, length-fair score and end condition the hierarchical
   method applies to each hypothesis; no per-window theta estimation in either):
   ``phmm_only_ms`` the experiment's baseline, on the hierarchy's own fast kernel (scaled
   bidiagonal solves over blocks of starts, every window from a start a prefix of its pass,
   exact wherever a window could win); ``phmm_only_logspace_ms`` the log-space batched pass
   per start (the earlier baseline; same windows chosen, tested); ``phmm_only_per_window_ms``
   window by window (each window's own emissions and forward pass, as a system without
   shared prefixes would: 40 random windows per (recording, action), scaled to the number of
   windows searched). With prefixes shared the PHMM costs O(S) per (start, length) cell, the
   order of the PSM's own O(N_s) per window, so the filter can save only a constant factor
   there; against window-by-window scoring it saves about a factor L.

The PHMM's number of states and covariance regulariser are chosen per task by 3-fold
cross-validation inside the training split (the config's default); --quick uses the quick data
set (2 recordings per task: 1 train, 1 test, no cross-validation), so its accuracies say
little. Without --recordings the embedded set is used (generated and cached on first use;
the quick set goes to out/kitchen-quick).
"""

from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
from hmmlearn.hmm import GaussianHMM  # noqa: E402

from core.experiments.kitchen import (  # noqa: E402
    DEFAULT_RECORDINGS,
    CvConfig,
    KitchenConfig,
    frame_positions,
    load_task_recordings,
    plot_kitchen,
    run_kitchen,
    split_recordings,
    train_task_models,
)
from core.io import KITCHEN_TASKS  # noqa: E402
from core.recognition import (  # noqa: E402
    extract_action,
    extract_phmm_only,
    select_hypotheses,
    window_log_likelihoods,
)
from core.semantic.subsequence import score_subsequences  # noqa: E402

REPEATS = 5


def _hmmlearn_model(phmm, theta) -> GaussianHMM:
    model = GaussianHMM(phmm.n_states, covariance_type="full")
    model.startprob_ = phmm.startprob
    model.transmat_ = phmm.transmat
    model.means_ = phmm.means(theta)
    model.covars_ = phmm.covars
    return model


def _best_of(fn, repeats: int = REPEATS) -> float:
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return 1e3 * best


def score30(config: KitchenConfig, root: Path, result) -> dict[str, float]:
    """Time ours vs hmmlearn on the 30 hypotheses of every held-out (recording, action), and
    the three extractions best of 3, interleaved per (recording, action), on the models the
    experiment used (its cross-validated S and c per task)."""
    ours_ms, theirs_ms, naive_ms, log_ms, diff = [], [], [], [], 0.0
    hier_ms, phmm_ms = [], []
    rng = np.random.default_rng(0)
    for task, outcome in zip(config.tasks, result.tasks, strict=True):
        recs = load_task_recordings(root, task)
        seq = np.random.SeedSequence([config.seed, KITCHEN_TASKS.index(task)])
        train, test = split_recordings(recs, config.train_fraction, np.random.default_rng(seq))
        chosen = config
        if outcome.chosen:
            chosen = replace(config, phmm=replace(
                config.phmm, n_states=int(outcome.chosen["n_phmm_states"]),
                covar_reg=float(outcome.chosen["covar_reg"])))
        models = train_task_models(train, tuple(s.action for s in train[0].labels), chosen)
        for rec in test:
            x, theta = frame_positions(rec), rec.object_position
            for model in models.values():
                every = score_subsequences(model.psm, rec.events, model.min_length,
                                           model.max_length)
                top = select_hypotheses(every, config.extraction.n_hypotheses,
                                        config.extraction.selection)

                def ours(m=model, top=top, x=x, theta=theta):
                    return window_log_likelihoods(m.phmm, m.phmm.log_emissions(x, theta),
                                                  top.starts, top.ends)

                def theirs(m=model, top=top, x=x, theta=theta):
                    h = _hmmlearn_model(m.phmm, theta)
                    return np.array([h.score(x[s:e]) for s, e in zip(top.starts, top.ends,
                                                                      strict=True)])

                diff = max(diff, float(np.max(np.abs(ours() - theirs()))))
                pick = rng.choice(len(every), min(40, len(every)), replace=False)
                t0 = time.perf_counter()
                for s, e in zip(every.starts[pick], every.ends[pick], strict=True):
                    model.phmm.log_likelihood(x[s:e], theta)
                naive_ms.append(1e3 * (time.perf_counter() - t0) * len(every) / len(pick))
                ours_ms.append(_best_of(ours))
                theirs_ms.append(_best_of(theirs))
                for out, kernel in ((hier_ms, None), (phmm_ms, "scaled"), (log_ms, "log")):
                    out.append(_best_of(lambda m=model, x=x, rec=rec, c=chosen, k=kernel:
                                        _extract(m, rec, x, c, k), 3))
    return {"score30_ms": float(np.mean(ours_ms)), "hmmlearn_score30_ms": float(np.mean(theirs_ms)),
            "phmm_vs_hmmlearn_max_abs_diff": diff,
            "phmm_only_per_window_ms": float(np.mean(naive_ms)),
            "phmm_only_logspace_ms": float(np.mean(log_ms)),
            "hierarchical_best_ms": float(np.mean(hier_ms)),
            "phmm_only_best_ms": float(np.mean(phmm_ms))}


def _extract(model, rec, x, config: KitchenConfig, kernel: str | None):
    """The experiment's hierarchical call (kernel None) or its PHMM-only call on ``kernel``."""
    if kernel is None:
        ex = config.extraction
        return extract_action(model, rec.events, x, rec.object_position, ex.n_hypotheses,
                              ex.score, ex.selection, ex.refine)
    return extract_phmm_only(model, rec.events, x, rec.object_position, config.extraction.score,
                             kernel)


def paired(result, a: str = "hierarchical", b: str = "phmm_only") -> dict[str, float]:
    """Per held-out recording accuracy a - b: mean, sd, wins, losses, ties, sign-test p."""
    from scipy.stats import binomtest

    d = np.array([o.accuracy[a] - o.accuracy[b] for t in result.tasks for o in t.recordings])
    wins, losses = int(np.sum(d > 1e-12)), int(np.sum(d < -1e-12))
    p = binomtest(wins, wins + losses).pvalue if wins + losses else 1.0
    return {"n": int(d.size), "mean_diff": float(d.mean()), "sd_diff": float(d.std(ddof=1)),
            "wins": wins, "losses": losses, "ties": int(d.size - wins - losses),
            "sign_test_p": float(p)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--recordings", default="")
    parser.add_argument("--plots", default="")
    args = parser.parse_args()
    root = args.recordings
    if not root:
        from core.sim.kitchen_dataset import generate_kitchen

        target = DEFAULT_RECORDINGS.parent / "out" / "kitchen-quick" if args.quick else (
            DEFAULT_RECORDINGS)
        generate_kitchen(target, seed=0, quick=args.quick)
        root = str(target)
    # the quick set has one training recording per task: nothing to cross-validate
    config = KitchenConfig(recordings_dir=root, cv=CvConfig(folds=0 if args.quick else 3))
    t0 = time.perf_counter()
    result = run_kitchen(config)
    wall = time.perf_counter() - t0
    timing = score30(config, Path(root), result)
    if args.plots:
        plot_kitchen(result, Path(args.plots))

    print(f"kitchen extraction, held-out recordings ({wall:.1f} s)")
    print(f"{'task':8s} {'test':>4s} {'hier.':>7s} {'psm':>7s} {'phmm':>7s} {'thesis':>7s}"
          f" {'F1@50':>6s} {'edit':>6s}")
    thesis = {"milk": 0.90, "cereal": 0.92, "box": 0.92, "bottle": 0.89, "peg": 0.89}
    for t in result.tasks:
        f1 = np.mean([o.segmental["hierarchical"]["f1_50"] for o in t.recordings])
        edit = np.mean([o.segmental["hierarchical"]["edit"] for o in t.recordings])
        print(f"{t.task:8s} {len(t.test_ids):4d} {t.accuracy['hierarchical']:7.3f} "
              f"{t.accuracy['psm_only']:7.3f} {t.accuracy['phmm_only']:7.3f} "
              f"{thesis[t.task]:7.2f} {f1:6.2f} {edit:6.2f}")
    acc = result.accuracy
    print(f"{'mean':8s} {'':4s} {acc['hierarchical']:7.3f} {acc['psm_only']:7.3f} "
          f"{acc['phmm_only']:7.3f} {np.mean(list(thesis.values())):7.3f}")
    ms = result.milliseconds
    print(f"ms per extraction: hierarchical {ms['hierarchical']:.1f}, PSM only "
          f"{ms['psm_only']:.1f}, PHMM only {ms['phmm_only']:.1f} "
          f"(speed-up {ms['phmm_only'] / ms['hierarchical']:.1f}x); PHMM only window by window "
          f"{timing['phmm_only_per_window_ms']:.0f} ms "
          f"({timing['phmm_only_per_window_ms'] / ms['hierarchical']:.0f}x)")
    best_h, best_p = timing["hierarchical_best_ms"], timing["phmm_only_best_ms"]
    best_log = timing["phmm_only_logspace_ms"]
    print(f"best of 3, interleaved: hierarchical {best_h:.2f} ms, PHMM only {best_p:.2f} ms "
          f"({best_p / best_h:.2f}x), PHMM only log-space {best_log:.2f} ms "
          f"({best_log / best_h:.2f}x)")
    print(f"30 hypotheses: ours {timing['score30_ms']:.2f} ms, hmmlearn "
          f"{timing['hmmlearn_score30_ms']:.2f} ms "
          f"({timing['hmmlearn_score30_ms'] / timing['score30_ms']:.1f}x), max |diff| "
          f"{timing['phmm_vs_hmmlearn_max_abs_diff']:.2e} nats")
    pair = paired(result)
    print(f"paired, per recording, hierarchical - PHMM only: mean {pair['mean_diff']:+.4f} "
          f"(sd {pair['sd_diff']:.4f}, n {pair['n']}), wins {pair['wins']}, losses "
          f"{pair['losses']}, ties {pair['ties']}, sign test p = {pair['sign_test_p']:.3f}")
    out = {
        "bench": "extraction",
        "accuracy": {t.task: round(t.accuracy["hierarchical"], 4) for t in result.tasks},
        "mean_accuracy": round(acc["hierarchical"], 4),
        "psm_only": round(acc["psm_only"], 4),
        "phmm_only": round(acc["phmm_only"], 4),
        "hierarchical_ms": round(ms["hierarchical"], 3),
        "phmm_only_ms": round(ms["phmm_only"], 3),
        "score30_ms": round(timing["score30_ms"], 3),
        "hmmlearn_score30_ms": round(timing["hmmlearn_score30_ms"], 3),
        "phmm_vs_hmmlearn_max_abs_diff": timing["phmm_vs_hmmlearn_max_abs_diff"],
        "phmm_only_per_window_ms": round(timing["phmm_only_per_window_ms"], 1),
        "phmm_only_logspace_ms": round(timing["phmm_only_logspace_ms"], 3),
        "hierarchical_best_ms": round(timing["hierarchical_best_ms"], 3),
        "phmm_only_best_ms": round(timing["phmm_only_best_ms"], 3),
        "speedup_vs_phmm_only": round(ms["phmm_only"] / ms["hierarchical"], 2),
        "speedup_best_vs_phmm_only": round(best_p / best_h, 2),
        "speedup_best_vs_logspace": round(timing["phmm_only_logspace_ms"] / best_h, 2),
        "speedup_vs_per_window": round(timing["phmm_only_per_window_ms"] / ms["hierarchical"], 1),
        "paired_hier_minus_phmm": {k: round(v, 4) if isinstance(v, float) else v
                                   for k, v in pair.items()},
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
