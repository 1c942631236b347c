"""``/docs`` and ``/redoc`` render in Chromium with every request beyond this server cut off."""

from __future__ import annotations

import pytest

from server.app import create_app
from tests.server.live_server import live_server

pytestmark = pytest.mark.browser


def _offline_page(browser, base: str):
    page = browser.new_page()
    page.set_default_timeout(90_000)  # a loaded 2-core machine
    outside: list[tuple[str, str]] = []

    def route(r) -> None:
        if r.request.url.startswith(base):
            r.continue_()
        else:
            outside.append((r.request.resource_type, r.request.url))
            r.abort()

    page.route("**/*", route)
    return page, outside


def test_the_api_docs_render_without_the_network(browser, settings) -> None:
    app = create_app(settings.replace(studio=False))
    with live_server(app) as base:
        page, outside = _offline_page(browser, base)
        page.goto(f"{base}/docs")
        page.wait_for_selector(".swagger-ui .info .title", timeout=90_000)
        assert "Apprentice" in page.inner_text(".swagger-ui .info .title")
        page.wait_for_selector("[data-path=\"/api/runs\"]", timeout=90_000)
        page.goto(f"{base}/redoc")
        page.wait_for_selector("h1", timeout=90_000)
        assert "Apprentice" in page.inner_text("h1")
        # no script or style came from elsewhere (ReDoc's footer asks a CDN for its logo only)
        assert [u for kind, u in outside if kind in ("script", "stylesheet", "fetch")] == []
        page.close()
