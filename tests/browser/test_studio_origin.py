"""Chromium against a loopback server: a page of another origin cannot upload, a name that
rebinds to 127.0.0.1 is refused, and the studio and the landing page (same origin) still work."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import httpx

from server.app import create_app
from server.studio import TAB_NAMES
from tests.browser.conftest import CHROMIUM, CHROMIUM_FLAGS, wait_until
from tests.server.live_server import live_server

_UPLOAD = """async () => {
const form = new FormData();
form.append("task", "milk");
form.append("files", new Blob(["[0, 1, 0, 1]"]), "events.json");
const r = await fetch("%s/api/recordings", {method: "POST", body: form%s});
return r.type === "opaque" ? "opaque" : r.status;
}"""
_NO_CORS = ', mode: "no-cors"'  # a form post: the browser sends it, the page cannot read it


@contextmanager
def _foreign_site() -> Iterator[str]:
    """Another origin (another port of this machine) serving an empty page."""

    class Page(BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 - the http.server name
            body = b"<!doctype html><title>elsewhere</title>"
            self.send_response(200)
            self.send_header("content-type", "text/html")
            self.send_header("content-length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args) -> None:
            pass

    site = ThreadingHTTPServer(("127.0.0.1", 0), Page)
    threading.Thread(target=site.serve_forever, daemon=True).start()
    try:
        yield f"http://127.0.0.1:{site.server_address[1]}"
    finally:
        site.shutdown()
        site.server_close()


def _total(base: str) -> int:
    return httpx.get(f"{base}/api/recordings").json()["total"]


def test_a_cross_site_upload_is_refused_and_the_same_origin_studio_works(
        browser, settings) -> None:
    app = create_app(settings)
    with live_server(app) as base, _foreign_site() as elsewhere:
        before = _total(base)
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.goto(elsewhere)
        assert page.evaluate(_UPLOAD % (base, _NO_CORS)) == "opaque"
        assert _total(base) == before  # the form post from another origin stored nothing

        page.goto(f"{base}/")  # the landing page: its own origin
        status = page.evaluate(_UPLOAD % ("", ""))
        assert status == 201
        assert _total(base) == before + 1
        new = [r for r in httpx.get(f"{base}/api/recordings").json()["items"]
               if r["source"] == "uploaded"]
        assert httpx.delete(f"{base}/api/recordings/{new[0]['id']}").status_code == 204

        studio = app.state.studio
        page.goto(studio.url)  # viser's own page and websocket: same origin
        wait_until(lambda: len(studio.server.get_clients()) == 1, what="the studio connection")
        for name in TAB_NAMES:
            page.get_by_role("tab", name=name).wait_for(timeout=15_000)
        page.close()


def test_a_name_rebound_to_loopback_is_refused(browser, settings) -> None:
    app = create_app(settings)
    with live_server(app) as base:
        port = base.rsplit(":", 1)[1]
        rebinding = browser.browser_type.launch(executable_path=str(CHROMIUM), args=[
            *CHROMIUM_FLAGS, "--host-resolver-rules=MAP evil.example 127.0.0.1"])
        try:
            page = rebinding.new_page()
            response = page.goto(f"http://evil.example:{port}/api/recordings")
            assert response is not None and response.status == 400
            assert "DNS rebinding" in page.content()
            studio = app.state.studio
            page.goto(f"http://evil.example:{studio.port}/")  # viser's page holds no data ...
            page.wait_for_timeout(3000)
            assert len(studio.server.get_clients()) == 0  # ... and its websocket is refused
        finally:
            rebinding.close()
