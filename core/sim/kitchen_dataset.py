"""The embedded kitchen data set: scripted demonstrations rendered and written as recordings.

Counts follow the thesis (4.1): milk 20, cereal 23, box 21, bottle 20, peg 12. Recording
``<task>-<i:03d>`` is generated from ``numpy.random.SeedSequence([seed, task index, i])``, so a
recording does not depend on which others are generated (``quick`` makes the first two of each
task, the same ones a full run makes). Each recording holds rgb.mp4, depth.npz (uint16 mm),
trajectory.npz (hand at 100 Hz, object position), events.npz (from the vision pipeline, run on
the decoded video and the stored depth, as on an upload), gt_contacts.npz (MuJoCo contacts,
for evaluating the vision only) and scene.npz (the objects' and the hand's shapes and MuJoCo
poses at every frame, for the studio's 3-D view; recordings made before it have none).
Generation is cached: a recording already present, valid and made by the same
:data:`GENERATOR_VERSION` and seed is skipped.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from core.errors import InvalidParameter, RecordingFormatError
from core.io import (
    KITCHEN_TASKS,
    Recording,
    Segment,
    depth_to_mm,
    read_video,
    save_recording,
    validate_recording,
    write_mp4,
)
from core.semantic.vision import VisionParams, process_frames
from core.sim.kitchen import FPS, KitchenScene, plan_demo, record_demo, sample_layout

__all__ = [
    "GENERATOR_VERSION",
    "KITCHEN_COUNTS",
    "QUICK_COUNT",
    "recording_id",
    "make_recording",
    "generate_kitchen",
]

GENERATOR_VERSION = "kitchen-7"
"""The generator's version, stored in each recording; a recording of another is rebuilt.

What each version changed: docs/experiments/kitchen.md.
"""
KITCHEN_COUNTS: dict[str, int] = {"milk": 20, "cereal": 23, "box": 21, "bottle": 20, "peg": 12}
QUICK_COUNT = 2


def recording_id(task: str, index: int) -> str:
    """The id of demonstration ``index`` of ``task``, e.g. ``milk-007``."""
    return f"{task}-{index:03d}"


def _rng(seed: int, task: str, index: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, KITCHEN_TASKS.index(task), index]))


def codec_roundtrip(rgb: np.ndarray, fps: float) -> np.ndarray:
    """The frames as a reader of rgb.mp4 sees them (mp4v encode + decode), (T, H, W, 3) RGB."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "v.mp4"
        write_mp4(path, rgb, fps)
        return read_video(path)


def make_recording(task: str, index: int, seed: int = 0, width: int = 320, height: int = 240,
                   vision: VisionParams = VisionParams()) -> Recording:
    """Simulate, render and analyse one demonstration; the result is in memory.

    Raises:
        InvalidParameter: unknown task or negative index.
    """
    if task not in KITCHEN_TASKS:
        raise InvalidParameter(f"task {task!r} is unknown; kitchen tasks: {KITCHEN_TASKS}")
    if index < 0:
        raise InvalidParameter(f"index must be >= 0, got {index}")
    rng = _rng(seed, task, index)
    layout = sample_layout(task, rng)
    plan = plan_demo(layout, rng)
    scene = KitchenScene(layout, width, height)
    try:
        clip = record_demo(scene, plan, rng)
    finally:
        scene.close()
    depth_m = depth_to_mm(clip.depth).astype(np.float32) * np.float32(1e-3)
    result = process_frames(codec_roundtrip(clip.rgb, FPS), depth_m, scene.camera, vision)
    return Recording(
        id=recording_id(task, index), task=task, source="generated", fps=float(FPS),
        frame_count=int(clip.rgb.shape[0]),
        labels=tuple(Segment(a, s, e) for a, s, e in clip.segments),
        label_source="ground_truth", t=clip.t, position=clip.hand,
        object_position=clip.object_position, events=result.events,
        relations=result.relations, pairs=result.pairs, gt_contacts=clip.contacts,
        gt_pairs=clip.contact_pairs, camera=scene.camera, rgb=clip.rgb, depth=depth_m,
        scene=clip.scene,
        extra={"generator": GENERATOR_VERSION, "seed": seed, "index": index,
               "speed": plan.speed, "layout": {k: list(v) for k, v in layout.objects.items()},
               "trajectory_rate": 100.0, "depth_noise": "kinect (Nguyen 2012)"},
    )


def _cached(folder: Path, seed: int) -> bool:
    if not (folder / "recording.json").is_file():
        return False
    try:
        meta = validate_recording(folder)
    except RecordingFormatError:
        return False
    extra = meta.get("extra", {})
    return extra.get("generator") == GENERATOR_VERSION and extra.get("seed") == seed


def generate_kitchen(
    out_dir: str | os.PathLike,
    seed: int = 0,
    quick: bool = False,
    on_progress: Callable[[int, dict[str, float]], None] | None = None,
    *,
    tasks: Sequence[str] = KITCHEN_TASKS,
    count: int | None = None,
) -> list[Path]:
    """Build (or complete) the kitchen data set under ``out_dir``.

    Args:
        out_dir: the recordings directory.
        seed: data set seed; recordings are deterministic from it.
        quick: only the first :data:`QUICK_COUNT` demonstrations of each task.
        on_progress: called after each recording as ``on_progress(step, {"done", "total"})``.
        tasks: restrict to these tasks (for tests and partial builds).
        count: demonstrations per task instead of the thesis's counts (or QUICK_COUNT).

    Returns:
        The recording folders, in task order.

    Raises:
        InvalidParameter: unknown task or negative count.
    """
    out = Path(out_dir)
    bad = [t for t in tasks if t not in KITCHEN_TASKS]
    if bad or (count is not None and count < 0):
        raise InvalidParameter(f"tasks {list(tasks)} / count {count!r}: tasks must be among "
                               f"{KITCHEN_TASKS}, count >= 0")
    jobs = [(t, i) for t in tasks
            for i in range(count if count is not None
                           else QUICK_COUNT if quick else KITCHEN_COUNTS[t])]
    paths = []
    for step, (task, i) in enumerate(jobs):
        folder = out / recording_id(task, i)
        if not _cached(folder, seed):
            rec = make_recording(task, i, seed)
            save_recording(out, rec, overwrite=folder.exists())
        paths.append(folder)
        if on_progress is not None:
            on_progress(step + 1, {"done": float(step + 1), "total": float(len(jobs))})
    _write_index(out, seed, quick, paths)
    return paths


def _write_index(out: Path, seed: int, quick: bool, paths: list[Path]) -> None:
    index = {"generator": GENERATOR_VERSION, "seed": seed, "quick": quick,
             "recordings": [p.name for p in paths]}
    tmp = out / ".kitchen-index.json.tmp"
    tmp.write_text(json.dumps(index, indent=1), encoding="utf-8")
    os.replace(tmp, out / "kitchen-index.json")
