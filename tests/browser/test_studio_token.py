"""Chromium reaches a public server's studio only through the token-checked proxy."""

from __future__ import annotations

from pathlib import Path

from server.app import create_app
from server.studio import TAB_NAMES
from tests.browser.conftest import open_tab, wait_until
from tests.server.live_server import live_server


def test_the_studio_loads_through_the_proxy_with_a_token(browser, settings,
                                                         tmp_path: Path) -> None:
    app = create_app(settings.replace(host="0.0.0.0", token="s3cret"))
    with live_server(app) as base:
        studio = app.state.studio
        assert studio.server.get_host() == "127.0.0.1"
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.set_default_timeout(90_000)  # a loaded 2-core machine
        sockets: list[str] = []
        page.on("websocket", lambda ws: sockets.append(ws.url))

        refused = page.goto(f"{base}/studio/")
        assert refused is not None and refused.status == 401
        assert "access token" in page.content()
        assert len(studio.server.get_clients()) == 0

        page.goto(f"{base}/?token=s3cret")  # a link to the landing page logs the browser in
        link = page.locator("#studio-link")
        wait_until(lambda: link.get_attribute("href") == f"{base}/studio/",
                   what="the landing page to link the proxied studio")
        link.click()
        wait_until(lambda: len(studio.server.get_clients()) == 1, what="the studio connection")
        for name in TAB_NAMES:
            page.get_by_role("tab", name=name).wait_for(timeout=60_000)
        open_tab(page, "Learn")
        page.get_by_text("Start a learning run").wait_for(timeout=60_000)
        page.screenshot(path=str(tmp_path / "studio_through_proxy.png"))

        assert page.url.startswith(f"{base}/studio/")
        assert sockets and all(url == base.replace("http", "ws") + "/studio" for url in sockets)
        assert "s3cret" not in page.evaluate("document.cookie")  # HttpOnly
        page.close()
