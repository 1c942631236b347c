"""Chromium: the arrow keys step the playback frame and leave viser's camera where it was.

viser turns its camera while an arrow key is held; the studio keeps the arrow keys for its
frame steps. The camera's pose is the one the browser reports to the server (viser sends it
whenever the camera moves); a held key that turned the camera (50 deg/s in viser) would move it
by about 20 degrees in the 0.4 s it is held here. W, which the studio leaves to the camera,
must still move it: the check sees a camera that moves.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.io import save_recording
from server.app import create_app
from tests.browser.conftest import focus_scene, open_studio, press_until, wait_until
from tests.server.conftest import make_recording

HOLD_MS = 400


@pytest.fixture
def studio_settings(settings, tmp_path: Path):
    root = tmp_path / "recordings"
    save_recording(root, make_recording("milk-00", "milk", frames=90, seed=0))
    return settings.replace(recordings_dir=root)


def _pose(client) -> np.ndarray:
    cam = client.camera
    return np.r_[np.asarray(cam.position, float), np.asarray(cam.wxyz, float)]


def _settled_pose(client, page) -> np.ndarray:
    """The camera's pose once two reports 0.5 s apart agree."""
    last = _pose(client)
    for _ in range(20):
        page.wait_for_timeout(500)
        now = _pose(client)
        if np.allclose(now, last, atol=1e-9):
            return now
        last = now
    return last


def _hold(page, key: str) -> None:
    page.keyboard.down(key)
    page.wait_for_timeout(HOLD_MS)
    page.keyboard.up(key)


def test_arrow_keys_step_the_frame_and_leave_the_camera(browser, studio_settings,
                                                        tmp_path: Path) -> None:
    app = create_app(studio_settings)
    with TestClient(app):
        studio = app.state.studio
        page = open_studio(browser, studio)
        client = next(iter(studio.server.get_clients().values()))
        studio.library_tab.select("milk-00")
        wait_until(lambda: studio.playback.rec is not None, what="milk-00 loaded")
        page.get_by_role("tab", name="Library").wait_for(timeout=60_000)
        focus_scene(page, 500, 450)  # the canvas, away from any input; the key script runs
        before = _settled_pose(client, page)
        page.screenshot(path=str(tmp_path / "keys_before.png"))

        for key, frame, was in (("ArrowRight", 1, 0), ("ArrowRight", 2, 1), ("ArrowLeft", 1, 2)):
            press_until(page, key, lambda w=was: studio.playback.frame != w, hold_ms=HOLD_MS,
                        what=f"{key} to step to frame {frame}")
            assert studio.playback.frame == frame, (key, studio.playback.frame)
        _hold(page, "ArrowUp")
        after = _settled_pose(client, page)
        page.screenshot(path=str(tmp_path / "keys_after_arrows.png"))
        assert studio.playback.frame == 1
        assert np.allclose(after, before, atol=1e-6), (before, after)

        _hold(page, "KeyW")  # the camera's own keys still work: the check can see a move
        moved = _settled_pose(client, page)
        assert not np.allclose(moved, after, atol=1e-3), "W should move viser's camera"
        assert studio.playback.frame == 1
        page.close()
