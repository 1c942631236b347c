"""Chromium: a press or a drag on a time plot moves the shared time cursor (scrubbing).

The mouse goes to the pixel of a frame computed here from the chart's plot area and the
recording's time span (frame k of T at k / (T - 1) of the width); the cursor's frame is read
from the studio's playback, the frame every view (scene, RGB, Label tab) follows.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from core.io import save_recording
from server.app import create_app
from server.studio.playback import EVENTS_TITLE, PATH_TITLE
from tests.browser.conftest import open_studio, open_tab, wait_until
from tests.server.conftest import make_recording

FRAMES = 90


@pytest.fixture
def scrub_settings(settings, tmp_path: Path):
    root = tmp_path / "recordings"
    save_recording(root, make_recording("milk-00", "milk", frames=FRAMES, seed=0))
    return settings.replace(recordings_dir=root)


class Plot:
    """Pixels of frames on a time plot's plot area."""

    def __init__(self, page, title: str) -> None:
        chart = page.locator(".uplot").filter(has=page.locator(".u-title", has_text=title))
        chart.wait_for()
        chart.scroll_into_view_if_needed()
        box = chart.locator(".u-over").bounding_box()
        assert box is not None and box["width"] > 100, box
        self.page, self.box = page, box

    def x(self, frame: int) -> float:
        return self.box["x"] + self.box["width"] * frame / (FRAMES - 1)

    @property
    def y(self) -> float:
        return self.box["y"] + 0.5 * self.box["height"]


def test_pressing_and_dragging_on_a_plot_moves_the_cursor(browser, scrub_settings,
                                                          tmp_path: Path) -> None:
    app = create_app(scrub_settings)
    with TestClient(app):
        studio = app.state.studio
        page = open_studio(browser, studio)
        open_tab(page, "Library")
        studio.library_tab.select("milk-00")
        wait_until(lambda: studio.playback.rec is not None, what="milk-00 loaded")
        page.wait_for_function("window.__apprenticeScrub === true", timeout=60_000)
        assert studio.playback.frame == 0

        path = Plot(page, PATH_TITLE)
        page.mouse.click(path.x(61), path.y)  # a press puts the cursor under the pointer
        wait_until(lambda: studio.playback.frame == 61 == studio.label_tab.slider.value,
                   timeout=30, what="the cursor (and the Label tab's player) at frame 61")

        events = Plot(page, EVENTS_TITLE)
        seen: set[int] = set()
        page.mouse.move(events.x(10), events.y)
        page.mouse.down()
        for f in range(10, 81, 5):  # a slow drag to the right: the cursor follows on the way
            page.mouse.move(events.x(f), events.y)
            page.wait_for_timeout(150)
            seen.add(studio.playback.frame)
        page.mouse.up()
        wait_until(lambda: studio.playback.frame == 80, timeout=30,
                   what=f"the cursor at frame 80 (at {studio.playback.frame})")
        between = {f for f in seen if 10 <= f < 80}
        assert len(between) >= 3, f"the cursor should move while dragging, saw {sorted(seen)}"
        page.screenshot(path=str(tmp_path / "scrubbed.png"))
        page.close()
