"""Fixtures for the REST tests: an app on a data folder with a few small recordings."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.experiments.registry import EXPERIMENTS
from core.io import Recording, Segment, save_recording
from server.app import create_app
from tests.server.fake_experiments import COUNT


def make_recording(rid: str, task: str = "milk", frames: int = 60, seed: int = 0,
                   video: bool = True) -> Recording:
    """A small, valid recording: a hand path, events with three bursts, optional video."""
    rng = np.random.default_rng(seed)
    fps = 30.0
    t = np.arange(0, (frames - 1) / fps + 1e-9, 0.01)
    position = np.stack([np.sin(t), np.cos(t), 0.1 * t], axis=1) + 0.001 * rng.normal(
        size=(len(t), 3))
    events = np.zeros(frames, np.uint8)
    events[[5, frames // 2, frames - 5]] = 1
    rgb = None
    if video:
        rgb = np.zeros((frames, 48, 64, 3), np.uint8)
        for k in range(frames):
            rgb[k, :, : 1 + k % 64] = (200, 40, 40)
    third = frames // 3
    labels = (Segment("reach", 0, third), Segment("pour", third, 2 * third),
              Segment("withdraw", 2 * third, frames))
    return Recording(id=rid, task=task, source="generated", fps=fps, frame_count=frames,
                     labels=labels, label_source="ground_truth", t=t, position=position,
                     object_position=np.array([0.4, 0.1, 0.0]), events=events, rgb=rgb)


@pytest.fixture
def embedded(tmp_path: Path) -> Path:
    root = tmp_path / "recordings"
    for i in range(3):
        save_recording(root, make_recording(f"milk-{i:02d}", "milk", seed=i))
    save_recording(root, make_recording("peg-00", "peg", seed=9, video=False))
    return root


@pytest.fixture
def client(settings, embedded: Path):
    app = create_app(settings.replace(studio=False, recordings_dir=embedded),
                     experiments={**EXPERIMENTS, "count": COUNT})
    with TestClient(app) as c:
        yield c


def files_on_disk(root: Path) -> set[str]:
    """Every file under ``root`` (relative paths)."""
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()}
