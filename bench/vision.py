"""Vision benchmark: RGB-D -> semantic events on kitchen demonstrations.

Generates fresh demonstrations with an evaluation seed (1000; the pipeline's parameters and the
camera were chosen on seeds 0 and 1, 3 demonstrations per task each), renders them, runs the
vision pipeline on the decoded mp4 and the stored (millimetre) depth, and matches detected
events with the ground-truth contact changes from MuJoCo within +-3 frames.

    python bench/vision.py [--quick] [--per-task N] [--seed S]

Figures: process_fps (vision only, one core, 320x240), render_fps (physics + RGB-D rendering +
depth noise, frames per second of wall time), event precision and recall, overall and per task,
and the same figures for as many events placed at random frames (``chance_*``): the pipeline's
events carry timing information only as far as they beat that.
"""

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("MUJOCO_GL", "egl")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.io import KITCHEN_TASKS, depth_to_mm  # noqa: E402
from core.semantic.vision import event_frames, match_events, process_frames  # noqa: E402
from core.sim.kitchen import FPS, KitchenScene, plan_demo, record_demo, sample_layout  # noqa: E402
from core.sim.kitchen_dataset import _rng, codec_roundtrip  # noqa: E402

TOLERANCE = 3  # [frames]


def run_one(task: str, index: int, seed: int) -> dict:
    rng = _rng(seed, task, index)
    layout = sample_layout(task, rng)
    plan = plan_demo(layout, rng)
    scene = KitchenScene(layout)
    t0 = time.perf_counter()
    clip = record_demo(scene, plan, rng)
    render_s = time.perf_counter() - t0
    cam = scene.camera
    scene.close()
    rgb = codec_roundtrip(clip.rgb, FPS)
    depth = depth_to_mm(clip.depth).astype(np.float32) * np.float32(1e-3)
    t0 = time.perf_counter()
    res = process_frames(rgb, depth, cam)
    process_s = time.perf_counter() - t0
    det = np.flatnonzero(res.events)
    m = match_events(det, event_frames(clip.contacts), TOLERANCE)
    hand = np.array(["hand" in p for p in clip.contact_pairs[:, 0]])
    m_hand = match_events(det, event_frames(clip.contacts[:, hand]), TOLERANCE)
    m_obj = match_events(det, event_frames(clip.contacts[:, ~hand]), TOLERANCE)
    chance = chance_match(det.size, rgb.shape[0], event_frames(clip.contacts),
                          np.random.default_rng([seed, index, KITCHEN_TASKS.index(task)]))
    return {"frames": int(rgb.shape[0]), "render_s": render_s, "process_s": process_s,
            "match": np.array(m), "hand": np.array(m_hand), "objects": np.array(m_obj),
            "chance": chance}


def chance_match(n_events: int, n_frames: int, truth: np.ndarray, rng: np.random.Generator,
                 draws: int = 200) -> np.ndarray:
    """Mean match counts of ``n_events`` event frames drawn uniformly at random (no repeats).

    The yardstick for recall and precision: a detector that fires as often as ours but at random
    times. Recall near this figure would mean the events carry no timing information.
    """
    n = min(n_events, n_frames - 1)
    counts = [match_events(rng.choice(np.arange(1, n_frames), n, replace=False), truth,
                           TOLERANCE) for _ in range(draws)]
    return np.mean(np.array(counts, float), axis=0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one demonstration per task")
    ap.add_argument("--per-task", type=int, default=6,
                    help="demonstrations per task (6: about 220 true events; with 3, about 100,"
                         " recall's sampling error is +-0.04)")
    ap.add_argument("--seed", type=int, default=1000, help="evaluation seed")
    args = ap.parse_args()
    per_task = 1 if args.quick else args.per_task
    zero = {"frames": 0, "render_s": 0.0, "process_s": 0.0, "match": np.zeros(4),
            "hand": np.zeros(4), "objects": np.zeros(4), "chance": np.zeros(4)}
    rows, total = {}, dict(zero)
    for task in KITCHEN_TASKS:
        acc = dict(zero)
        for i in range(per_task):
            r = run_one(task, i, args.seed)
            for k in acc:
                acc[k] = acc[k] + r[k]
                total[k] = total[k] + r[k]
        rows[task] = acc
    print(f"vision benchmark: seed {args.seed}, {per_task} demonstration(s) per task, "
          f"320x240, events matched within +-{TOLERANCE} frames")
    print(f"{'task':8s} {'frames':>7s} {'gt ev':>6s} {'det ev':>7s} {'prec':>6s} {'recall':>7s}"
          f" {'chance r':>9s} {'proc fps':>9s} {'rend fps':>9s}")
    per = {}
    for task, a in rows.items():
        m, ch = a["match"], a["chance"]
        p, r = m[0] / max(m[1], 1), m[2] / max(m[3], 1)
        per[task] = {"precision": round(float(p), 3), "recall": round(float(r), 3),
                     "chance_recall": round(float(ch[2] / max(ch[3], 1)), 3),
                     "detected": int(m[1]), "true": int(m[3])}
        print(f"{task:8s} {a['frames']:7d} {int(m[3]):6d} {int(m[1]):7d} {p:6.2f} {r:7.2f}"
              f" {ch[2] / max(ch[3], 1):9.2f} {a['frames'] / a['process_s']:9.1f}"
              f" {a['frames'] / a['render_s']:9.1f}")
    m = total["match"]
    out = {
        "bench": "vision",
        "process_fps": round(total["frames"] / total["process_s"], 1),
        "render_fps": round(total["frames"] / total["render_s"], 1),
        "event_precision": round(float(m[0] / max(m[1], 1)), 3),
        "event_recall": round(float(m[2] / max(m[3], 1)), 3),
        "per_task": per,
        "chance_precision": round(float(total["chance"][0] / max(total["chance"][1], 1)), 3),
        "chance_recall": round(float(total["chance"][2] / max(total["chance"][3], 1)), 3),
        "recall_hand_object": round(float(total["hand"][2] / max(total["hand"][3], 1)), 3),
        "recall_object_object": round(float(total["objects"][2] / max(total["objects"][3], 1)),
                                      3),
        "frames": int(total["frames"]),
        "seed": args.seed,
        "tolerance_frames": TOLERANCE,
    }
    print(f"targets: process_fps >= 30 ({out['process_fps'] >= 30}), "
          f"recall >= 0.8 ({out['event_recall'] >= 0.8})")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
