"""Chromium opens the studio: it connects, draws the robot's nodes, shows the tabs.

That a node reached the browser is checked by what the browser draws: the orange first link
shows as orange pixels in the WebGL canvas, and hiding that one node from the server makes them
go away (so the pixels are that node, not something else orange).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from fastapi.testclient import TestClient
from PIL import Image

from server.app import create_app
from server.studio import TAB_NAMES
from tests.browser.conftest import open_tab, wait_until


def _orange_pixels(page, path: Path) -> int:
    page.screenshot(path=str(path))
    # The middle of the canvas, clear of the GUI panel and of viser's notification toasts.
    rgb = np.asarray(Image.open(path).convert("RGB")).astype(int)[160:, 330:930]
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    return int(((r > 150) & (g > 60) & (g < r - 50) & (b < g - 30)).sum())


def test_studio_shows_the_robot_and_the_tabs(browser, settings, tmp_path: Path) -> None:
    app = create_app(settings)
    with TestClient(app) as client:
        studio = app.state.studio
        url = client.get("/api/health").json()["studio_url"]
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.set_default_timeout(90_000)  # a loaded 2-core machine
        page.goto(url)
        wait_until(lambda: len(studio.server.get_clients()) == 1, what="the studio connection")
        for name in TAB_NAMES:
            page.get_by_role("tab", name=name).wait_for(timeout=60_000)
        open_tab(page, "Learn")
        page.get_by_text("Start a learning run").wait_for(timeout=60_000)

        link = "/robot/link1/link1_geom"
        assert link in studio.scene.node_names
        assert {"/robot/link2", "/robot/hand/hand_geom", "/robot/cup/cup_geom"} <= set(
            studio.scene.node_names)
        shown = tmp_path / "studio.png"
        wait_until(lambda: _orange_pixels(page, shown) > 150, what="the orange link drawn")
        studio.scene.set_visible(link, False)
        hidden = tmp_path / "studio_link_hidden.png"
        wait_until(lambda: _orange_pixels(page, hidden) < 20, what="the hidden link to vanish")
        studio.scene.set_visible(link, True)
        wait_until(lambda: _orange_pixels(page, shown) > 150, what="the link drawn again")
        page.close()
