"""Vision benchmark: RGB-D -> semantic events on fresh kitchen demonstrations.

For every evaluation seed, 6 demonstrations per task are generated (the data set's generator:
``SeedSequence([seed, task, index])``), rendered, passed through the mp4 codec and the
millimetre depth format, and run through the vision pipeline with its frozen defaults. The
detected events are matched with the true events within +-3 frames.

The true events (``core.semantic.vision.ground_truth_events``) are the thesis's four kinds
(2.1.1): a pair of contact groups starts or stops touching (MuJoCo's contacts, plus the rules
of ``core.sim.kitchen.contacts``: a held object touches the hand, a cap on its thread the
bottle, poured milk the carton), or a group enters or leaves the image (at least 20 pixels of
it, from the simulator's segmentation). The ground truth is filtered by the vision's own rules:
visibility gaps of at most 15 frames are filled, then every series obeys the hold rule (a
state must hold 3 frames), so that the ground truth's chatter is no event either. Beside it,
the same figures against the contact changes alone (``contact_*``, the definition of earlier
versions of this bench) and against as many events placed at random frames (``chance_*``).

Protocol (issue 15; ``bench/protocol.py``): the defaults were chosen on the tuning seeds (0, 1),
the evaluation seeds are disjoint; a headline is the mean over the evaluation seeds with a 95 %
Student-t interval, and the JSON holds every seed's value. ``--quick`` runs the first two
evaluation seeds with 2 demonstrations per task.

    python bench/vision.py [--quick] [--seeds S ...] [--per-task N] [--ablation]
                           [--recordings DIR]

``--ablation`` also runs the pipeline with each stage switched off, on the same clips and
against the same ground truth. ``psm_vs_sec`` is bench/psm.py's PSM-against-SEC comparison on
the kitchen data set in ``--recordings`` (null when that set was not made by the current
generator). Processing speed is vision only, on one core (OpenCV and BLAS single-threaded),
from the process's CPU time; ``render_fps`` is physics + rendering + depth noise.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from dataclasses import replace  # noqa: E402
from pathlib import Path  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bench.protocol import Protocol, add_seed_arguments, headline  # noqa: E402
from core.io import KITCHEN_TASKS, depth_to_mm  # noqa: E402
from core.semantic.vision import (  # noqa: E402
    VisionParams,
    f1_score,
    ground_truth_events,
    ground_truth_tables,
    match_events,
    process_frames,
)
from core.sim.kitchen import FPS, KitchenScene, plan_demo, record_demo, sample_layout  # noqa: E402
from core.sim.kitchen_dataset import GENERATOR_VERSION, _rng, codec_roundtrip  # noqa: E402

TOLERANCE = 3  # [frames]
PROTOCOL = Protocol("vision", tuning_seeds=(0, 1), eval_seeds=(2011, 2012, 2013, 2014, 2015),
                    quick=2)
"""Spent: seeds 2001-2005 evaluated the settings before ``keep_distance`` and ``edge_shift``,
seeds 2006-2010 those before the keep distance's confirmation (``keep_evidence``)."""
PER_TASK, QUICK_PER_TASK = 6, 2
DEFAULTS = VisionParams()


def _variant(seg: dict | None = None, trk: dict | None = None, tch: dict | None = None,
             ev: dict | None = None) -> VisionParams:
    d = DEFAULTS
    return VisionParams(replace(d.segmentation, **(seg or {})), replace(d.tracking, **(trk or {})),
                        replace(d.touching, **(tch or {})), replace(d.events, **(ev or {})))


ABLATION = {
    "no motion prediction": _variant(trk={"predict": False}),
    "no split pieces": _variant(trk={"split": False}),
    "no re-identification": _variant(trk={"reid_frames": 0}),
    "no depth check of overlaps": _variant(trk={"overlap_depth": 10.0}),
    "no gap filling": _variant(ev={"fill_gap": 0}),
    "no hold rule": _variant(ev={"hold": 1}),
    "no edge refinement": _variant(ev={"edge_level": 0.0}),
    "edge refinement unbounded": _variant(ev={"edge_shift": 300}),
    "no keep distance (8 mm)": _variant(tch={"keep_distance": DEFAULTS.touching.touch_distance}),
    "keep distance unconfirmed": _variant(ev={"keep_evidence": 1}),
    "no objects from tracks": _variant(ev={"group": False}),
    "no thin-object depth edges": _variant(seg={"thin_edges": False}),
    "touching on the measured depth": _variant(tch={"depth": "raw"}),
    "with normal edges (30 deg)": _variant(seg={"normal_edge_deg": 30.0}),
}
"""Each variant switches one stage of the defaults off (or, the last, one option on)."""


def render(task: str, index: int, seed: int) -> tuple[dict, float]:
    """One demonstration as the vision sees it (decoded video, mm depth) and its ground truth."""
    rng = _rng(seed, task, index)
    layout = sample_layout(task, rng)
    plan = plan_demo(layout, rng)
    scene = KitchenScene(layout)
    t0 = time.perf_counter()
    try:
        clip = record_demo(scene, plan, rng)
    finally:
        scene.close()
    render_s = time.perf_counter() - t0
    milk = np.array(["milk" in p for p in clip.contact_pairs[:, 0]]) | np.array(
        ["milk" in p for p in clip.contact_pairs[:, 1]])
    return {"rgb": codec_roundtrip(clip.rgb, FPS),
            "depth": depth_to_mm(clip.depth).astype(np.float32) * np.float32(1e-3),
            "camera": scene.camera, "contacts": clip.contacts, "visible": clip.visible,
            "milk_pairs": milk, "milk_group": np.asarray(clip.group_names) == "milk"}, render_s


def truth_of(clip: dict) -> dict[str, np.ndarray]:
    """The true event frames: all kinds, contacts only, and those of the milk."""
    con, vis = ground_truth_tables(clip["contacts"], clip["visible"], DEFAULTS)
    assert vis is not None
    milk = np.concatenate([con[:, clip["milk_pairs"]], vis[:, clip["milk_group"]]], axis=1)
    changes = lambda t: np.flatnonzero(np.any(np.diff(t.astype(np.int8), axis=0), axis=1)) + 1  # noqa: E731
    return {"all": ground_truth_events(clip["contacts"], clip["visible"], DEFAULTS),
            "contacts": ground_truth_events(clip["contacts"], None, DEFAULTS),
            "milk": changes(milk)}


def score(clip: dict, truth: dict, params: VisionParams, rng: np.random.Generator | None
          ) -> dict[str, np.ndarray | float]:
    """Run the pipeline on a clip; match its events with every kind of truth."""
    t0 = time.process_time()
    res = process_frames(clip["rgb"], clip["depth"], clip["camera"], params)
    cpu = time.process_time() - t0
    det = np.flatnonzero(res.events)
    out: dict[str, np.ndarray | float] = {"cpu_s": cpu, "frames": float(len(res.events))}
    for name, tru in truth.items():
        out[name] = np.array(match_events(det, tru, TOLERANCE), float)
    if rng is not None:
        out["chance"] = chance_match(det.size, len(res.events), truth["all"], rng)
    return out


def chance_match(n_events: int, n_frames: int, truth: np.ndarray, rng: np.random.Generator,
                 draws: int = 200) -> np.ndarray:
    """Mean match counts of ``n_events`` event frames drawn uniformly at random (no repeats).

    The yardstick for recall and precision: a detector that fires as often as ours but at
    random times.
    """
    n = min(n_events, n_frames - 1)
    counts = [match_events(rng.choice(np.arange(1, n_frames), n, replace=False), truth,
                           TOLERANCE) for _ in range(draws)]
    return np.mean(np.array(counts, float), axis=0)


def _rates(m: np.ndarray) -> tuple[float, float, float]:
    p, r = float(m[0] / max(m[1], 1)), float(m[2] / max(m[3], 1))
    return p, r, f1_score(p, r)


def run_seed(seed: int, per_task: int, ablation: bool) -> dict:
    """Every demonstration of one evaluation seed: summed match counts per kind and task."""
    acc: dict = {"render_s": 0.0, "tasks": {t: np.zeros(4) for t in KITCHEN_TASKS},
                 "variants": {v: np.zeros(4) for v in ABLATION} if ablation else {}}
    for task in KITCHEN_TASKS:
        for i in range(per_task):
            clip, render_s = render(task, i, seed)
            acc["render_s"] += render_s
            truth = truth_of(clip)
            rng = np.random.default_rng([seed, i, KITCHEN_TASKS.index(task)])
            s = score(clip, truth, DEFAULTS, rng)
            for k, v in s.items():
                acc[k] = acc.get(k, 0.0) + v
            acc["tasks"][task] += s["all"]
            for name in acc["variants"]:
                acc["variants"][name] += score(clip, truth, ABLATION[name], None)["all"]
            print(f"  seed {seed} {task}-{i:03d}: {int(s['frames'])} frames, "
                  f"{int(s['all'][3])} true events, {int(s['all'][1])} detected", flush=True)
    return acc


def main() -> None:
    """Evaluate on the evaluation seeds; print a table per seed and the JSON line last."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_seed_arguments(ap, PROTOCOL)
    ap.add_argument("--per-task", type=int, default=None,
                    help=f"demonstrations per task and seed (default {PER_TASK}, "
                         f"{QUICK_PER_TASK} with --quick)")
    ap.add_argument("--ablation", action="store_true", help="also run each stage switched off")
    ap.add_argument("--recordings", type=Path, default=ROOT / "recordings",
                    help="kitchen data set for psm_vs_sec (bench/psm.py)")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    seeds = PROTOCOL.seeds(args)
    per_task = args.per_task or (QUICK_PER_TASK if args.quick else PER_TASK)
    print(f"vision benchmark: seeds {list(seeds)}, {per_task} demonstration(s) per task, "
          f"320x240, events matched within +-{TOLERANCE} frames, generator {GENERATOR_VERSION}")
    runs = {s: run_seed(s, per_task, args.ablation) for s in seeds}
    out = {"bench": "vision", **PROTOCOL.fields(seeds, args.quick)}
    out.update(_headlines(runs))
    out.update(_pooled(runs))
    if args.ablation:
        out["ablation"] = _ablation(runs)
    out["psm_vs_sec"] = _psm_vs_sec(args.recordings, args.quick)
    out.update({"per_task_demos": per_task, "tolerance_frames": TOLERANCE,
                "generator": GENERATOR_VERSION,
                "ground_truth": "contacts + visibility (>= 20 px, gaps <= 15 frames filled), "
                                "hold rule 3 frames"})
    _print_tables(runs, out)
    print(json.dumps(out))


def _headlines(runs: dict) -> dict:
    per: dict[str, dict[int, float]] = {}
    for seed, a in runs.items():
        p, r, f = _rates(a["all"])
        cp, cr, cf = _rates(a["contacts"])
        for name, v in (("event_precision", p), ("event_recall", r), ("event_f1", f),
                        ("contact_precision", cp), ("contact_recall", cr), ("contact_f1", cf),
                        ("milk_recall", _rates(a["milk"])[1]),
                        ("process_fps", a["frames"] / a["cpu_s"]),
                        ("render_fps", a["frames"] / a["render_s"])):
            per.setdefault(name, {})[seed] = round(v, 4)
    out: dict = {}
    for name, values in per.items():
        out.update(headline(name, values))
    return out


def _pooled(runs: dict) -> dict:
    chance = sum(a["chance"] for a in runs.values())
    tasks = {t: sum(a["tasks"][t] for a in runs.values()) for t in KITCHEN_TASKS}
    allm = sum(a["all"] for a in runs.values())
    return {"chance_precision": round(_rates(chance)[0], 4),
            "chance_recall": round(_rates(chance)[1], 4),
            "true_events": int(allm[3]), "detected_events": int(allm[1]),
            "frames": int(sum(a["frames"] for a in runs.values())),
            "per_task": {t: {"precision": round(_rates(m)[0], 3), "recall": round(_rates(m)[1], 3),
                             "true": int(m[3]), "detected": int(m[1])} for t, m in tasks.items()}}


def _ablation(runs: dict) -> dict:
    out = {}
    for name in ["defaults", *ABLATION]:
        per = {s: _rates(a["all"] if name == "defaults" else a["variants"][name])
               for s, a in runs.items()}
        row = {}
        for k, label in enumerate(("precision", "recall", "f1")):
            h = headline(label, {s: round(v[k], 4) for s, v in per.items()})
            row[f"{label}_mean"] = h[f"{label}_mean"]
            row[f"{label}_ci95"] = h[f"{label}_ci95"]
        out[name] = row
    return out


def _psm_vs_sec(root: Path, quick: bool) -> dict | None:
    """bench/psm.py's PSM-vs-SEC comparison on the data set, if the current generator made it."""
    index = root / "kitchen-index.json"
    if not index.is_file() or json.loads(index.read_text()).get("generator") != GENERATOR_VERSION:
        print(f"\npsm_vs_sec: no {GENERATOR_VERSION} data set under {root}: skipped "
              f"(build it with `apprentice generate kitchen --out {root}`)")
        return None
    import bench.psm as psm_bench  # noqa: PLC0415 - loaded only when the data set exists

    return psm_bench.bench_psm_vs_sec(quick, root)["psm_vs_sec"]


def _print_tables(runs: dict, out: dict) -> None:
    print(f"\n{'seed':>6} {'frames':>7} {'true':>5} {'det':>5} {'prec':>6} {'recall':>7} "
          f"{'F1':>6} {'c.prec':>7} {'c.rec':>6} {'milk r':>7} {'cpu fps':>8} {'rend fps':>9}")
    for seed, a in runs.items():
        p, r, f = _rates(a["all"])
        cp, cr, _ = _rates(a["contacts"])
        print(f"{seed:>6} {int(a['frames']):>7} {int(a['all'][3]):>5} {int(a['all'][1]):>5} "
              f"{p:>6.3f} {r:>7.3f} {f:>6.3f} {cp:>7.3f} {cr:>6.3f} {_rates(a['milk'])[1]:>7.3f} "
              f"{a['frames'] / a['cpu_s']:>8.1f} {a['frames'] / a['render_s']:>9.1f}")
    for name in ("event_precision", "event_recall", "event_f1", "process_fps"):
        ci = out[f"{name}_ci95"]
        ci_s = "" if ci is None else f" [{ci[0]:.3f}, {ci[1]:.3f}]"
        print(f"{name}: mean {out[f'{name}_mean']:.3f}{ci_s}")
    print(f"as many events at random frames: precision {out['chance_precision']:.3f}, "
          f"recall {out['chance_recall']:.3f}")
    for t, row in out["per_task"].items():
        print(f"  {t:8s} precision {row['precision']:.3f} recall {row['recall']:.3f} "
              f"({row['true']} true, {row['detected']} detected)")
    if "ablation" in out:
        print(f"\n{'ablation (mean over seeds)':<30} {'prec':>6} {'recall':>7} {'F1':>6}")
        for name, row in out["ablation"].items():
            print(f"{name:<30} {row['precision_mean']:>6.3f} {row['recall_mean']:>7.3f} "
                  f"{row['f1_mean']:>6.3f}")
    m = out
    print(f"targets (means over the evaluation seeds): recall >= 0.85 "
          f"({m['event_recall_mean'] >= 0.85}), precision >= 0.6 "
          f"({m['event_precision_mean'] >= 0.6}), process_fps >= 30 "
          f"({m['process_fps_mean'] >= 30})")


if __name__ == "__main__":
    main()
