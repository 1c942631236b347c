"""Chromium: a via-point run started in the Learn tab goes running -> done and its robot moves.

The run is started with the Start button; the status line the page shows must read
``running`` and later ``done``. The studio then points the camera at the replayed arm; frames
of the replay are picked with the tab's own controls and the canvas is screenshot: the same
frame twice gives (nearly) the same pixels, the first and the last frame clearly different
ones. Screenshots stay under the test's tmp_path.
"""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.io import save_recording
from server.app import create_app
from tests.browser.conftest import open_studio, open_tab, wait_until
from tests.server.conftest import make_recording

CANVAS = {"x": 0, "y": 0, "width": 950, "height": 900}  # left of the control panel
RUN = {"series": 1, "learner.iterations": 12, "learner.rollouts_per_iteration": 4,
       "learner.n_best": 4}


@pytest.fixture
def studio_settings(settings, tmp_path: Path):
    root = tmp_path / "recordings"
    save_recording(root, make_recording("milk-00", "milk", frames=90, seed=0))
    return settings.replace(recordings_dir=root, max_concurrent_runs=1)


def _canvas(page, path: Path) -> np.ndarray:
    png = page.screenshot(path=str(path), clip=CANVAS)
    return cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR).astype(int)


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels whose colour differs by more than 24 levels in some channel."""
    return float(np.mean(np.abs(a - b).max(axis=2) > 24))


def _settled(page, path: Path) -> np.ndarray:
    """Screenshot again until two in a row agree (the browser has drawn the new pose)."""
    last = _canvas(page, path)
    for _ in range(20):
        page.wait_for_timeout(250)
        now = _canvas(page, path)
        if _changed(last, now) < 1e-4:
            return now
        last = now
    return last


def test_a_run_from_the_learn_tab_runs_finishes_and_replays_its_robot(
        browser, studio_settings, tmp_path: Path) -> None:
    app = create_app(studio_settings)
    with TestClient(app) as client:
        studio = app.state.studio
        page = open_studio(browser, studio)
        open_tab(page, "Learn")
        learn = studio.learn_tab
        for key, value in RUN.items():
            learn.params[key].value = value
        page.get_by_role("button", name="Start").click()
        wait_until(lambda: len(client.get("/api/runs").json()) == 1, what="the run over REST")
        run_id = client.get("/api/runs").json()[0]["id"]
        assert client.get(f"/api/runs/{run_id}").json()["config"]["replay_every"] > 0

        page.get_by_text(re.compile(rf"{run_id} via-point: running")).wait_for(timeout=90_000)
        page.screenshot(path=str(tmp_path / "replay_running.png"))
        page.get_by_text(re.compile(rf"{run_id} via-point: done")).wait_for(timeout=60_000)
        assert client.get(f"/api/runs/{run_id}").json()["status"] == "done"
        status = page.get_by_text(re.compile(rf"{run_id} via-point: done")).inner_text()
        assert re.search(r"queued \S+ → running \S+ → done", status), status
        page.get_by_text(re.compile(r"frames over")).wait_for(timeout=60_000)

        wait_until(lambda: learn.replay.replay is not None, what="the replay")
        last = len(learn.replay.replay.t) - 1
        page.get_by_role("checkbox", name="Play").uncheck()
        wait_until(lambda: not learn.replay.playing, what="the replay paused by the page")
        learn.replay.look()
        learn.replay.show_frame(0)
        first = _settled(page, tmp_path / "replay_frame_first.png")
        again = _settled(page, tmp_path / "replay_frame_first_again.png")
        learn.replay.show_frame(last)
        final = _settled(page, tmp_path / "replay_frame_last.png")
        assert _changed(first, again) < 0.001, "the same frame should look the same"
        assert _changed(first, final) > 0.005, "the arm should move between the two frames"
        page.close()
