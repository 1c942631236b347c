"""The first-start data build shows its progress over REST, on the landing page and in the studio.

One real build (the motion examples, then one kitchen recording rendered by the generator's
child process): while it runs ``/api/health`` reports done < total, the done count equal to the
planned recordings found on disk (counted here, from the folders); the landing page and the
Library tab say the same in words instead of "(no recordings)". After it, health says done with
done == total and the recordings are listed.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from fastapi.testclient import TestClient

from core.motion.examples import MOTION_EXAMPLES
from server.app import create_app
from server.databuild import BuildPlan
from tests.browser.conftest import VIEWPORT, open_studio, wait_until

PLAN = BuildPlan(stages=(("--tasks", "box", "--count", "1"),), kitchen=("box-000",))
SITE = "http://apprentice.test"  # the landing page, answered by the app through TestClient


def _through(client: TestClient, route) -> None:
    """Answer the browser's request with the app's own answer."""
    r = client.get(route.request.url.removeprefix(SITE))
    route.fulfill(status=r.status_code, body=r.content,
                  headers={"content-type": r.headers.get("content-type", "text/plain")})


def _on_disk(root: Path) -> int:
    """Planned recordings whose recording.json is there (independent of the builder's count)."""
    ids = [e.id for e in MOTION_EXAMPLES] + ["box-000"]
    found = 0
    for rid in ids:
        meta = root / rid / "recording.json"
        if meta.is_file() and json.loads(meta.read_text())["extra"].get("generator"):
            found += 1
    return found


def test_health_landing_page_and_library_show_the_build(browser, settings,
                                                        tmp_path: Path) -> None:
    root = tmp_path / "recordings"
    app = create_app(settings.replace(recordings_dir=root, build_data=True), build_plan=PLAN)
    total = len(MOTION_EXAMPLES) + 1
    with TestClient(app) as client:
        studio = app.state.studio
        seen: list[dict] = []

        def building() -> bool:
            data = client.get("/api/health").json()["data"]
            seen.append(data)
            return data["status"] == "building" and data["done"] >= len(MOTION_EXAMPLES)

        wait_until(building, timeout=60, what="the build past the motion examples")
        data = seen[-1]
        assert data["total"] == total and data["done"] < total
        assert data["done"] == _on_disk(root)
        assert f"{data['done']}/{total} recordings" in data["text"]

        landing = browser.new_page(viewport=VIEWPORT)
        landing.route(f"{SITE}/**", lambda route: _through(client, route))
        landing.goto(f"{SITE}/")
        landing.get_by_text(re.compile(r"Building the demonstration data: \d+/\d+ "
                                       r"recordings")).wait_for(timeout=60_000)
        landing.screenshot(path=str(tmp_path / "landing_building.png"))

        page = open_studio(browser, studio)
        page.get_by_text(re.compile(r"Data:.*Building the demonstration data: \d+/\d+"))\
            .first.wait_for(timeout=60_000)
        page.screenshot(path=str(tmp_path / "library_building.png"))
        assert "(no recordings)" not in studio.library_tab.recording.options

        wait_until(lambda: client.get("/api/health").json()["data"]["status"] != "building",
                   timeout=300, what="the build to finish")
        data = client.get("/api/health").json()["data"]
        assert (data["status"], data["done"], data["total"]) == ("done", total, total), data
        assert _on_disk(root) == total
        listed = {r["id"] for r in client.get("/api/recordings?limit=50").json()["items"]}
        assert {"box-000", *(e.id for e in MOTION_EXAMPLES)} <= listed
        landing.reload()
        landing.get_by_text(f"The demonstration data is ready ({total} recordings).")\
            .wait_for(timeout=60_000)
        wait_until(lambda: not studio.library_tab.data_line.visible, timeout=10,
                   what="the studio's data line to go")
        landing.screenshot(path=str(tmp_path / "landing_done.png"))
        page.screenshot(path=str(tmp_path / "library_done.png"))
        page.close()
        landing.close()
