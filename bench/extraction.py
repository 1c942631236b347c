"""Benchmark of hierarchical action extraction on the kitchen recordings (thesis 4.1.4).

Run: python bench/extraction.py [--quick] [--speed] [--recordings DIR] [--plots DIR]

0. The headline: the thesis's own configuration (4.1.4) with theta estimated. Per task the
   same seeded 3/4 - 1/4 split as the kitchen experiment, a PSM and a PHMM of every action
   trained on the training recordings with the experiment's fixed defaults (N_s = 10, S = 8,
   c = 1e-5; no cross-validation, as the thesis set them by hand), and every action of every
   held-out recording extracted from the 30 best PSM windows (``selection="top"``), no
   refinement, no competitor background, each window scored at its own theta estimated by the
   PHMM's EM (``core.recognition.own_theta``; the recording's object position is not read).
   Beside it, each addition with its gain over the headline, on the same models: distinct
   windows (non-maximum suppression), refinement of the winner, refinement of every
   hypothesis with theta estimated again where each climb stops (``"each"``), and the
   competitors in the background (all of them: the API's default search); and the thesis
   configuration with the theta known, for reference. None of these settings was chosen on
   the kitchen data: the additions were developed on synthetic recordings (tests/server/tea.py,
   seeds 0-9; tests/recognition's reach, seed 0). Last, not a result of the product: the
   thesis configuration again on the simulator's true contact changes instead of the vision's
   events (training and test recordings alike; ``gt_contacts.npz`` filtered as the vision's
   evaluation filters it, :func:`core.semantic.vision.ground_truth_events`), which says how much
   of the headline's distance to the thesis is the events' and how much the search's; and, to
   tell the events' two faults apart, on the vision's events less every one no true change is
   near (within the vision's +-3 frames: precision 1 at the vision's recall), and on the
   vision's events with every true change none of them is near added (recall 1 at about the
   vision's precision).
1. The kitchen experiment (core.experiments.kitchen) with its defaults, theta known: per task a
   seeded 3/4 - 1/4 split, PSMs and PHMMs trained on the training recordings only (S and c by
   3-fold cross-validation inside the training split), every action of every held-out
   recording extracted by the hierarchical method (PSM's 30 -> PHMM, distinct, refined,
   competitors), PSM only and PHMM only (all windows); accuracy of Eq. (76) per task.
   Timings are per (recording, action) extraction, wall clock, one thread, one call each
   (``hierarchical_ms``, ``phmm_only_ms``: the experiment's own means, noisy on a shared
   machine), and again best of 3 per (recording, action), the methods taking turns in each of
   the 3 rounds (``hierarchical_best_ms``, ``phmm_only_best_ms``, ``phmm_only_logspace_ms``;
   per task in ``speed_by_task``), on the models the experiment used (its cross-validated S
   and c per task). The work timed is the same for both: one ``extract_*`` call from the
   recording's events and positions to an Extraction with the window, its score, its PHMM
   log-likelihood and its PSM score; both build the same per-recording tables (log emissions,
   background with competitors) and score windows with the same scaled kernel.
2. Scoring the 30 hypotheses with the PHMM (the same models): ours (the per-recording log
   emission matrix, then one batched log-space forward pass per distinct start) against
   hmmlearn's GaussianHMM.score called on each of the 30 windows (the same pi, A, Sigma and
   means mu_i(theta)); both give the plain log-likelihood (no final-state condition) and must
   agree. And 30 separate sequences of 300 samples (8 states, 3-D, a random left-right PHMM
   of core.trajectory.phmm.synthetic, seed 7; its ergodic twin beside), each scored by one
   ``PHMM.log_likelihood`` call against one ``GaussianHMM.score`` call, best of 7, interleaved
   (``hmmlearn_per_sequence_ratio`` = hmmlearn's time / ours).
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
4. Training that recovers a known PHMM (``w_recovery``): 20 random left-right PHMMs (8 states,
   3-D, theta 2-D; evaluation seeds 1000-1019, the starts were developed on seeds 0-9) and 20
   sequences of each whose lengths leave some before the last states
   (core.trajectory.phmm.synthetic); the fraction whose learned W correlates >= 0.95 with the
   true one, for the default training (the equal-split and the segmentation starts, best J)
   and beside it the equal split alone and 8 random alignments alone (seeded).
5. One extraction through the REST resource (``extract_api_ms``): an in-process server, a PSM
   and a PHMM of each action of the milk task trained over REST from the training split, and
   a 3-minute recording (the held-out milk recordings one after another, repeated, uploaded
   without its object position): the wall time of ``POST /api/extractions`` until its job is
   done.

--speed runs only the kitchen experiment (for its cross-validated models) and the timings of
sections 1-3, and prints their figures as the JSON line.

--quick uses the quick data set (2 recordings per task: 1 train, 1 test, no cross-validation)
and 5 known PHMMs (the first 5 evaluation seeds of bench/protocol.py), so its accuracies say
little; --seeds picks other known PHMMs (never the tuning seeds 0-9). Without --recordings the
embedded set is used (generated and cached on first use; the quick set goes to
out/kitchen-quick).
"""

from __future__ import annotations

import os

os.environ["OMP_NUM_THREADS"] = "1"
os.environ["OPENBLAS_NUM_THREADS"] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

# the repository first: a script's own folder (bench/) holds server.py, which would shadow the
# server package that section 5 imports
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402
import protocol as _protocol  # noqa: E402  (bench/protocol.py, beside this script)
from hmmlearn.hmm import GaussianHMM  # noqa: E402
from numpy.typing import NDArray  # noqa: E402

from core.errors import InvalidData  # noqa: E402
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
from core.io import KITCHEN_TASKS, Recording  # noqa: E402
from core.recognition import (  # noqa: E402
    extract_action,
    extract_phmm_only,
    recording_accuracy,
    select_hypotheses,
    window_log_likelihoods,
    window_scores,
)
from core.semantic.vision import ground_truth_events  # noqa: E402
from core.trajectory.phmm import (  # noqa: E402
    PHMM,
    random_phmm,
    sample_phmm,
    train_phmm,
    training_set,
    w_correlation,
)

PROTOCOL = _protocol.Protocol("extraction", tuning_seeds=tuple(range(10)),
                              eval_seeds=tuple(range(1000, 1020)), quick=5)
"""W recovery: the EM starts were developed on known PHMMs 0-9, evaluated on 1000-1019."""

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
    task_ms: dict[str, list[list[float]]] = {}
    states: dict[str, int] = {}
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
                every = window_scores(model.psm, rec.events, x, model.min_length,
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
                best = _interleaved([
                    lambda m=model, x=x, rec=rec, c=chosen, k=kernel: _extract(m, rec, x, c, k)
                    for kernel in (None, "scaled", "log")])
                for out, ms in zip((hier_ms, phmm_ms, log_ms), best, strict=True):
                    out.append(ms)
                task_ms.setdefault(task, []).append(best[:2])
                states[task] = model.phmm.n_states
    by_task = {t: {"n_phmm_states": states[t], "hierarchical_best_ms": float(np.mean(v, 0)[0]),
                   "phmm_only_best_ms": float(np.mean(v, 0)[1]),
                   "ratio": float(np.mean(v, 0)[1] / np.mean(v, 0)[0])}
               for t, v in task_ms.items()}
    return {"score30_ms": float(np.mean(ours_ms)), "hmmlearn_score30_ms": float(np.mean(theirs_ms)),
            "phmm_vs_hmmlearn_max_abs_diff": diff,
            "phmm_only_per_window_ms": float(np.mean(naive_ms)),
            "phmm_only_logspace_ms": float(np.mean(log_ms)),
            "hierarchical_best_ms": float(np.mean(hier_ms)),
            "phmm_only_best_ms": float(np.mean(phmm_ms)), "by_task": by_task}


def _interleaved(calls, repeats: int = 3) -> list[float]:
    """Best wall time [ms] of each call over ``repeats`` rounds, the calls taking turns in each
    round (so a burst of load on the shared machine falls on all of them alike)."""
    best = [np.inf] * len(calls)
    for _ in range(repeats):
        for i, call in enumerate(calls):
            t0 = time.perf_counter()
            call()
            best[i] = min(best[i], 1e3 * (time.perf_counter() - t0))
    return best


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


THESIS_ROWS = (  # name, theta known, selection, refine, competitors
    ("thesis", False, "top", "none", False),
    ("+ distinct", False, "distinct", "none", False),
    ("+ refine winner", False, "distinct", "winner", False),
    ("+ refine each", False, "distinct", "each", False),
    ("+ competitors", False, "distinct", "each", True),
    ("thesis, theta known", True, "top", "none", False),
)
TRUE_EVENTS_ROW = "thesis, true events"
"""The thesis configuration on the simulator's contact changes (not the product's figure)."""
NO_FALSE_ROW = "thesis, no false events"
NO_MISS_ROW = "thesis, no missed events"
"""The thesis configuration on the vision's events corrected by the truth (not the product's)."""
TOLERANCE = 3
"""[frames] a detected event this near a true one is right (bench/vision.py's tolerance)."""
THESIS_ACCURACY = {"milk": 0.90, "cereal": 0.92, "box": 0.92, "bottle": 0.89, "peg": 0.89}


def with_true_events(rec: Recording) -> Recording:
    """``rec`` with its events replaced by the true contact changes of its simulation.

    Raises:
        InvalidData: the recording has no ground-truth contacts (not a simulated one).
    """
    events = np.zeros(rec.frame_count, np.uint8)
    events[_true_frames(rec)] = 1
    return replace(rec, events=events)


def with_corrected_events(rec: Recording, drop_false: bool, add_missed: bool) -> Recording:
    """``rec`` with its (the vision's) events corrected by its simulation's contact changes.

    Args:
        rec: a simulated recording with events.
        drop_false: remove every event more than ``TOLERANCE`` frames from every true change.
        add_missed: add every true change more than ``TOLERANCE`` frames from every event.

    Raises:
        InvalidData: the recording has no ground-truth contacts or no events.
    """
    if rec.events is None:
        raise InvalidData(f"recording {rec.id!r} has no events to correct")
    truth, found = _true_frames(rec), np.flatnonzero(rec.events)
    near = np.abs(found[:, None] - truth[None, :]) <= TOLERANCE
    events = np.array(rec.events, np.uint8)
    if drop_false:
        events[found[~near.any(axis=1)]] = 0
    if add_missed:
        events[truth[~near.any(axis=0)]] = 1
    return replace(rec, events=events)


def _true_frames(rec: Recording) -> NDArray[np.int64]:
    """Frames (< T) of the recording's true contact changes (ground_truth_events, contacts)."""
    if rec.gt_contacts is None:
        raise InvalidData(f"recording {rec.id!r} has no gt_contacts.npz: not a simulated one")
    frames = ground_truth_events(rec.gt_contacts, None)
    return frames[frames < rec.frame_count]


EVENT_ROWS = {TRUE_EVENTS_ROW: with_true_events,
              NO_FALSE_ROW: lambda rec: with_corrected_events(rec, True, False),
              NO_MISS_ROW: lambda rec: with_corrected_events(rec, False, True)}
"""The rows on other events than the vision's, each with how a recording's are made."""


def thesis_table(config: KitchenConfig, root: Path) -> dict[str, dict[str, float]]:
    """Accuracy (76) per task of every row of THESIS_ROWS and of EVENT_ROWS."""
    fixed = replace(config, cv=replace(config.cv, folds=0),
                    extraction=replace(config.extraction, competitors=True))
    rows = THESIS_ROWS + tuple((name, False, "top", "none", False) for name in EVENT_ROWS)
    acc: dict[str, dict[str, list[float]]] = {name: {} for name, *_ in rows}
    ms: dict[str, list[float]] = {name: [] for name, *_ in rows}
    for task in config.tasks:
        recs = load_task_recordings(root, task)
        seq = np.random.SeedSequence([config.seed, KITCHEN_TASKS.index(task)])
        train, test = split_recordings(recs, config.train_fraction, np.random.default_rng(seq))
        actions = tuple(s.action for s in train[0].labels)
        with_comp = train_task_models(train, actions, fixed)
        alone = {a: replace(m, competitors=()) for a, m in with_comp.items()}
        other = {name: {a: replace(m, competitors=()) for a, m in train_task_models(
            [make(r) for r in train], actions, fixed).items()} for name, make in EVENT_ROWS.items()}
        for rec in test:
            x = frame_positions(rec)
            truth = {s.action: (s.start, s.end) for s in rec.labels}
            for name, known, selection, refine, competitors in rows:
                models = other[name] if name in EVENT_ROWS else (
                    with_comp if competitors else alone)
                events = EVENT_ROWS[name](rec).events if name in EVENT_ROWS else rec.events
                theta = rec.object_position if known else None
                t0 = time.perf_counter()
                found = {a: extract_action(m, events, x, theta, 30, "background",
                                           selection, refine) for a, m in models.items()}
                ms[name].append(1e3 * (time.perf_counter() - t0) / len(models))
                bounds = {a: (f.start, f.end) for a, f in found.items()}
                acc[name].setdefault(task, []).append(
                    recording_accuracy(bounds, truth, rec.frame_count))
    out: dict[str, dict[str, float]] = {}
    for name, per_task in acc.items():
        row = {t: float(np.mean(v)) for t, v in per_task.items()}
        out[name] = {**row, "mean": float(np.mean(list(row.values()))),
                     "ms": float(np.mean(ms[name]))}
    return out


def per_sequence_speed(repeats: int = 7) -> dict[str, float]:
    """Ours (PHMM.log_likelihood) vs hmmlearn (GaussianHMM.score) on 30 separate sequences."""
    rng = np.random.default_rng(7)
    left_right = random_phmm(rng, n_states=8, n_dims=3, n_params=2)
    ergodic = PHMM(np.full(8, 1 / 8), rng.dirichlet(np.full(8, 2.0), size=8), left_right.W,
                   left_right.b, left_right.covars, "ergodic")
    out: dict[str, float] = {}
    for name, model in (("left_right", left_right), ("ergodic", ergodic)):
        thetas = rng.uniform(-0.2, 0.2, size=(30, 2))
        seqs = [sample_phmm(model, th, 300, rng)[0] for th in thetas]
        reference = GaussianHMM(8, covariance_type="full")
        reference.startprob_, reference.transmat_ = model.startprob, model.transmat
        reference.covars_ = model.covars

        def ours(model=model, seqs=seqs, thetas=thetas):
            return [model.log_likelihood(x, th) for x, th in zip(seqs, thetas, strict=True)]

        def theirs(model=model, seqs=seqs, thetas=thetas, h=reference):
            values = []
            for x, th in zip(seqs, thetas, strict=True):
                h.means_ = model.means(th)
                values.append(h.score(x))
            return values

        diff = float(np.max(np.abs(np.subtract(ours(), theirs()))))
        best_ours, best_theirs = np.inf, np.inf
        for _ in range(repeats):  # interleaved
            best_ours = min(best_ours, _best_of(ours, 1))
            best_theirs = min(best_theirs, _best_of(theirs, 1))
        out[f"{name}_ours_ms"], out[f"{name}_hmmlearn_ms"] = best_ours, best_theirs
        out[f"{name}_ratio"] = best_theirs / best_ours
        out[f"{name}_max_abs_diff"] = diff
    return out


def w_recovery(seeds: tuple[int, ...]) -> dict[str, object]:
    """The fraction of known PHMMs whose learned W correlates >= 0.95, per way of starting."""
    ways = {"default": {}, "equal_only": {"starts": ("equal",)}}
    hits: dict[str, list[float]] = {"default": [], "equal_only": [], "random8": []}
    for seed in seeds:
        rng = np.random.default_rng(seed)
        true = random_phmm(rng)
        seqs, thetas = training_set(true, rng)
        for name, kw in ways.items():
            fit = train_phmm(seqs, thetas, 8, n_iter=200, **kw)
            hits[name].append(w_correlation(fit.model, true))
        fit = train_phmm(seqs, thetas, 8, n_iter=200, starts=(), restarts=8,
                         rng=np.random.default_rng([seed, 1]))
        hits["random8"].append(w_correlation(fit.model, true))
    out: dict[str, object] = {name: float(np.mean(np.array(c) >= 0.95))
                              for name, c in hits.items()}
    out["median_correlation_default"] = float(np.median(hits["default"]))
    out["median_correlation_equal_only"] = float(np.median(hits["equal_only"]))
    out.update(_protocol.headline("w_recovered", {
        seed: float(c >= 0.95) for seed, c in zip(seeds, hits["default"], strict=True)}))
    return out


def extract_api(config: KitchenConfig, root: Path, task: str = "milk",
                seconds: float = 180.0) -> dict[str, float]:
    """The wall time of one extraction of a 3-minute recording through the REST resource."""
    import io
    import tempfile

    from fastapi.testclient import TestClient

    from server.app import create_app
    from server.config import Settings

    recs = load_task_recordings(root, task)
    seq = np.random.SeedSequence([config.seed, KITCHEN_TASKS.index(task)])
    train, test = split_recordings(recs, config.train_fraction, np.random.default_rng(seq))
    with tempfile.TemporaryDirectory() as tmp:
        settings = Settings(data_dir=Path(tmp) / "data", recordings_dir=root, studio=False,
                            request_timeout_s=120.0)
        with TestClient(create_app(settings)) as client:
            actions = [s.action for s in train[0].labels]
            for action in actions:
                for kind in ("psm", "phmm"):
                    r = client.post("/api/models", json={"kind": kind, "action": action,
                                                         "recordings": [r.id for r in train]})
                    assert r.status_code == 201, r.text
            fps = test[0].fps
            pieces, total = [], 0
            while total < seconds * fps:
                for rec in test:
                    pieces.append(rec)
                    total += rec.frame_count
            events = np.concatenate([r.events for r in pieces])[: int(seconds * fps)]
            t = np.arange(int(seconds * 100)) / 100.0
            path = np.concatenate([frame_positions(r) for r in pieces])[: len(events)]
            frame_t = np.arange(len(events)) / fps
            position = np.stack([np.interp(t, frame_t, path[:, d]) for d in range(3)], axis=1)
            buf = io.BytesIO()
            np.savez(buf, t=t, position=position)
            files = [("files", ("trajectory.npz", buf.getvalue())),
                     ("files", ("events.json", json.dumps(events.astype(int).tolist()).encode()))]
            r = client.post("/api/recordings", data={"task": task, "fps": str(fps)}, files=files)
            assert r.status_code == 201, r.text
            rid = r.json()["id"]
            t0 = time.perf_counter()
            job = client.post("/api/extractions", json={"recording": rid, "actions": actions,
                                                        "wait_s": 20}).json()
            while job["status"] not in ("done", "failed", "cancelled"):
                time.sleep(0.05)
                job = client.get(f"/api/extractions/{job['id']}").json()
            wall = 1e3 * (time.perf_counter() - t0)
            assert job["status"] == "done", job
    return {"extract_api_ms": wall, "extract_api_frames": float(len(events)),
            "extract_api_actions": float(len(actions))}


def _print_thesis(table: dict[str, dict[str, float]], tasks: tuple[str, ...]) -> None:
    print("thesis configuration (30 best PSM windows, no refinement, no competitors), theta "
          "estimated; each addition beside it")
    print(f"{'configuration':25s} " + " ".join(f"{t:>7s}" for t in tasks)
          + f" {'mean':>7s} {'gain':>7s} {'ms':>7s}")
    head = table["thesis"]["mean"]
    for name, row in table.items():
        print(f"{name:25s} " + " ".join(f"{row[t]:7.3f}" for t in tasks)
              + f" {row['mean']:7.3f} {row['mean'] - head:+7.3f} {row['ms']:7.1f}")
    print(f"{'thesis (reported)':25s} " + " ".join(f"{THESIS_ACCURACY[t]:7.2f}" for t in tasks))


def _print_kitchen(result, wall: float, timing: dict[str, float]) -> None:
    print(f"kitchen experiment, theta known, held-out recordings ({wall:.1f} s)")
    print(f"{'task':8s} {'test':>4s} {'hier.':>7s} {'psm':>7s} {'phmm':>7s} {'thesis':>7s}"
          f" {'F1@50':>6s} {'edit':>6s}")
    for t in result.tasks:
        f1 = np.mean([o.segmental["hierarchical"]["f1_50"] for o in t.recordings])
        edit = np.mean([o.segmental["hierarchical"]["edit"] for o in t.recordings])
        print(f"{t.task:8s} {len(t.test_ids):4d} {t.accuracy['hierarchical']:7.3f} "
              f"{t.accuracy['psm_only']:7.3f} {t.accuracy['phmm_only']:7.3f} "
              f"{THESIS_ACCURACY[t.task]:7.2f} {f1:6.2f} {edit:6.2f}")
    acc, ms = result.accuracy, result.milliseconds
    print(f"{'mean':8s} {'':4s} {acc['hierarchical']:7.3f} {acc['psm_only']:7.3f} "
          f"{acc['phmm_only']:7.3f} {np.mean(list(THESIS_ACCURACY.values())):7.3f}")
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
    print("  per task: " + ", ".join(
        f"{t} (S = {r['n_phmm_states']}) {r['hierarchical_best_ms']:.2f} vs "
        f"{r['phmm_only_best_ms']:.2f} ms ({r['ratio']:.2f}x)"
        for t, r in timing["by_task"].items()))
    print(f"30 hypotheses: ours {timing['score30_ms']:.2f} ms, hmmlearn "
          f"{timing['hmmlearn_score30_ms']:.2f} ms "
          f"({timing['hmmlearn_score30_ms'] / timing['score30_ms']:.1f}x), max |diff| "
          f"{timing['phmm_vs_hmmlearn_max_abs_diff']:.2e} nats")


def _speed_fields(result, timing: dict, speed: dict[str, float]) -> dict[str, object]:
    """The JSON figures of the timings (the full run's and --speed's)."""
    ms = result.milliseconds
    return {
        "hmmlearn_per_sequence_ratio": round(speed["left_right_ratio"], 2),
        "hmmlearn_per_sequence_ratio_ergodic": round(speed["ergodic_ratio"], 2),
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
        "speedup_best_vs_phmm_only": round(timing["phmm_only_best_ms"]
                                           / timing["hierarchical_best_ms"], 2),
        "speedup_best_vs_logspace": round(timing["phmm_only_logspace_ms"]
                                          / timing["hierarchical_best_ms"], 2),
        "speedup_vs_per_window": round(timing["phmm_only_per_window_ms"] / ms["hierarchical"], 1),
        "speedup_best_vs_per_window": round(timing["phmm_only_per_window_ms"]
                                            / timing["hierarchical_best_ms"], 1),
        "speed_by_task": {t: {k: round(v, 3) if isinstance(v, float) else v
                              for k, v in row.items()} for t, row in timing["by_task"].items()},
    }


def _print_speed(speed: dict[str, float]) -> None:
    print(f"30 separate sequences of 300 samples, 8 states, 3-D: left-right ours "
          f"{speed['left_right_ours_ms']:.2f} ms, hmmlearn {speed['left_right_hmmlearn_ms']:.2f}"
          f" ms ({speed['left_right_ratio']:.2f}x); ergodic ours {speed['ergodic_ours_ms']:.2f}"
          f" ms, hmmlearn {speed['ergodic_hmmlearn_ms']:.2f} ms ({speed['ergodic_ratio']:.2f}x);"
          f" max |diff| {max(speed['left_right_max_abs_diff'], speed['ergodic_max_abs_diff']):.1e}"
          " nats")


def speed_only(config: KitchenConfig, root: Path, quick: bool) -> None:
    """--speed: the kitchen experiment (for its cross-validated models), then sections 2-3."""
    t0 = time.perf_counter()
    result = run_kitchen(config)
    wall = time.perf_counter() - t0
    timing = score30(config, root, result)
    _print_kitchen(result, wall, timing)
    speed = per_sequence_speed()
    _print_speed(speed)
    print(json.dumps({"bench": "extraction", "speed_only": True, "quick": quick,
                      **_speed_fields(result, timing, speed)}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    _protocol.add_seed_arguments(parser, PROTOCOL)
    parser.add_argument("--recordings", default="")
    parser.add_argument("--plots", default="")
    parser.add_argument("--speed", action="store_true",
                        help="only the speed figures: the kitchen experiment (for its models), "
                             "then sections 2-3")
    args = parser.parse_args()
    seeds = PROTOCOL.seeds(args)  # refuses a tuning seed before anything runs
    root = args.recordings
    if not root:
        from core.sim.kitchen_dataset import generate_kitchen

        target = DEFAULT_RECORDINGS.parent / "out" / "kitchen-quick" if args.quick else (
            DEFAULT_RECORDINGS)
        generate_kitchen(target, seed=0, quick=args.quick)
        root = str(target)
    # the quick set has one training recording per task: nothing to cross-validate
    config = KitchenConfig(recordings_dir=root, cv=CvConfig(folds=0 if args.quick else 3))
    if args.speed:
        speed_only(config, Path(root), args.quick)
        return
    t0 = time.perf_counter()
    table = thesis_table(config, Path(root))
    thesis_wall = time.perf_counter() - t0
    _print_thesis(table, config.tasks)
    print(f"({thesis_wall:.1f} s)")
    t0 = time.perf_counter()
    result = run_kitchen(config)
    wall = time.perf_counter() - t0
    timing = score30(config, Path(root), result)
    if args.plots:
        plot_kitchen(result, Path(args.plots))
    _print_kitchen(result, wall, timing)
    pair = paired(result)
    print(f"paired, per recording, hierarchical - PHMM only: mean {pair['mean_diff']:+.4f} "
          f"(sd {pair['sd_diff']:.4f}, n {pair['n']}), wins {pair['wins']}, losses "
          f"{pair['losses']}, ties {pair['ties']}, sign test p = {pair['sign_test_p']:.3f}")
    speed = per_sequence_speed()
    _print_speed(speed)
    recovery = w_recovery(seeds)
    print(f"W recovered (corr >= 0.95) of {len(seeds)} known PHMMs (seeds {list(seeds)}): "
          f"default {recovery['default']:.2f}, equal split alone "
          f"{recovery['equal_only']:.2f}, 8 random alignments {recovery['random8']:.2f}; median "
          f"correlation {recovery['median_correlation_default']:.3f} vs "
          f"{recovery['median_correlation_equal_only']:.3f}")
    api = extract_api(config, Path(root))
    print(f"one extraction through POST /api/extractions: {api['extract_api_ms']:.0f} ms for "
          f"{api['extract_api_frames']:.0f} frames, {api['extract_api_actions']:.0f} actions")
    acc = result.accuracy
    thesis = table["thesis"]
    out = {
        "bench": "extraction",
        "thesis_config": {**{t: round(thesis[t], 4) for t in config.tasks},
                          "mean": round(thesis["mean"], 4), "theta_estimated": True},
        "theta_estimated": True,
        "additions": {name: {"mean": round(row["mean"], 4),
                             "gain": round(row["mean"] - thesis["mean"], 4),
                             **{t: round(row[t], 4) for t in config.tasks},
                             "ms": round(row["ms"], 1)}
                      for name, row in table.items()
                      if name != "thesis" and name not in EVENT_ROWS},
        **{key: {**{t: round(table[name][t], 4) for t in config.tasks},
                 "mean": round(table[name]["mean"], 4)}
           for key, name in (("thesis_config_true_events", TRUE_EVENTS_ROW),
                             ("thesis_config_no_false_events", NO_FALSE_ROW),
                             ("thesis_config_no_missed_events", NO_MISS_ROW))},
        "w_recovery": round(float(recovery["default"]), 3),
        "w_recovery_ci95": recovery["w_recovered_ci95"],
        **PROTOCOL.fields(seeds, args.quick),
        "w_recovery_equal_only": round(float(recovery["equal_only"]), 3),
        "w_recovery_random8": round(float(recovery["random8"]), 3),
        "extract_api_ms": round(api["extract_api_ms"], 1),
        "accuracy": {t.task: round(t.accuracy["hierarchical"], 4) for t in result.tasks},
        "mean_accuracy": round(acc["hierarchical"], 4),
        "psm_only": round(acc["psm_only"], 4),
        "phmm_only": round(acc["phmm_only"], 4),
        **_speed_fields(result, timing, speed),
        "paired_hier_minus_phmm": {k: round(v, 4) if isinstance(v, float) else v
                                   for k, v in pair.items()},
    }
    print(json.dumps(out))


if __name__ == "__main__":
    main()
