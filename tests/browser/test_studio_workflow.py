"""Chromium drives the studio on the REST app's own objects: label with a hotkey, run, watch.

What the browser does must be what REST sees: a segment added with a hotkey is returned by
``GET /api/recordings/{id}/labels``; a run started with the Start button is listed by
``GET /api/runs`` and its learning curve grows on the server side while it runs. Screenshots
stay under the test's tmp_path.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from core.io import save_recording
from server.app import create_app
from tests.browser.conftest import focus_scene, open_studio, open_tab, press_until, wait_until
from tests.server.conftest import make_recording


@pytest.fixture
def studio_settings(settings, tmp_path: Path):
    root = tmp_path / "recordings"
    save_recording(root, make_recording("milk-00", "milk", frames=90, seed=0))
    save_recording(root, make_recording("peg-00", "peg", frames=60, seed=1, video=False))
    return settings.replace(recordings_dir=root, max_concurrent_runs=1)


def _open(browser, studio, n_clients: int):
    page = open_studio(browser, studio, n_clients)
    page.get_by_role("tab", name="Label").wait_for(timeout=60_000)
    return page


def _segments(client: TestClient, rid: str) -> list[dict]:
    return client.get(f"/api/recordings/{rid}/labels").json()["segments"]


def test_a_hotkey_segment_is_seen_over_rest(browser, studio_settings, tmp_path: Path) -> None:
    app = create_app(studio_settings)
    with TestClient(app) as client:
        studio = app.state.studio
        page = _open(browser, studio, 1)
        open_tab(page, "Library")
        studio.library_tab.select("milk-00")
        wait_until(lambda: studio.playback.rec is not None and studio.playback.rec.id == "milk-00",
                   what="milk-00 loaded")
        page.screenshot(path=str(tmp_path / "library.png"))
        open_tab(page, "Label")
        page.get_by_text("Hotkeys:").wait_for(timeout=60_000)
        before = _segments(client, "milk-00")
        assert studio.playback.frame == 0
        focus_scene(page)  # the canvas, away from the tab button and the frame slider
        for frame in (1, 2, 3):  # one frame a press, never two
            press_until(page, "ArrowRight", lambda f=frame: studio.playback.frame >= f,
                        what=f"ArrowRight to step to frame {frame}")
            assert studio.playback.frame == frame
        studio.label_tab.length.value = 4
        expected = {"action": "pour", "start": 3, "end": 7}
        press_until(page, "2", lambda: expected in _segments(client, "milk-00"),  # pour
                    what="the segment over REST")
        assert len(_segments(client, "milk-00")) == len(before) + 1
        page.screenshot(path=str(tmp_path / "label.png"))
        page.close()


def test_two_pages_see_the_same_label(browser, studio_settings, tmp_path: Path) -> None:
    app = create_app(studio_settings)
    with TestClient(app) as client:
        studio = app.state.studio
        first = _open(browser, studio, 1)
        second = _open(browser, studio, 2)
        for page in (first, second):
            open_tab(page, "Label")
        studio.library_tab.select("peg-00")
        wait_until(lambda: studio.label_tab.rec is not None and studio.label_tab.rec.id == "peg-00",
                   what="peg-00 in the label tab")
        focus_scene(first)
        studio.playback.seek(40)
        studio.label_tab.length.value = 10
        press_until(first, "2", lambda: {"action": "insert", "start": 40, "end": 50} in  # insert
                    _segments(client, "peg-00"), what="the segment over REST")
        second.get_by_text("insert [40, 50)").first.wait_for(timeout=60_000)
        assert "insert [40, 50)" in second.inner_text("body")
        # And REST -> studio: labels replaced over REST reach both pages.
        client.put("/api/recordings/peg-00/labels",
                   json={"segments": [{"action": "reach", "start": 1, "end": 9}]})
        first.get_by_text("reach [1, 9)").first.wait_for(timeout=60_000)
        second.get_by_text("reach [1, 9)").first.wait_for(timeout=60_000)
        assert _segments(client, "peg-00") == [{"action": "reach", "start": 1, "end": 9}]
        for page in (first, second):
            assert "reach [1, 9)" in page.inner_text("body")
        second.screenshot(path=str(tmp_path / "second_page.png"))
        first.close()
        second.close()


def test_a_run_started_in_the_browser_grows_its_curve(browser, studio_settings,
                                                      tmp_path: Path) -> None:
    app = create_app(studio_settings)
    with TestClient(app) as client:
        studio = app.state.studio
        page = _open(browser, studio, 1)
        open_tab(page, "Learn")
        learn = studio.learn_tab
        assert learn.experiment.value == "via-point"
        for key, value in {"series": 2, "learner.iterations": 12,
                           "learner.rollouts_per_iteration": 4, "learner.n_best": 4}.items():
            learn.params[key].value = value
        page.get_by_role("button", name="Start").click()
        wait_until(lambda: len(client.get("/api/runs").json()) == 1, what="the run over REST")
        run_id = client.get("/api/runs").json()[0]["id"]
        wait_until(lambda: learn.run_id == run_id, what="the tab following the run")
        sizes = []

        def grew() -> bool:
            sizes.append(int(learn.chart.data[0].size) if learn.run_id == run_id else 0)
            return sizes[-1] >= 12

        wait_until(grew, timeout=120, what="the learning curve to reach 12 iterations")
        assert len(set(sizes)) > 1, "the curve should grow in steps while the run runs"
        page.get_by_text(re.compile(r"[1-9][0-9]* iterations reported")).wait_for(timeout=60_000)
        page.screenshot(path=str(tmp_path / "learn_running.png"))
        wait_until(lambda: client.get(f"/api/runs/{run_id}").json()["status"] == "done",
                   timeout=120, what="the run to finish")
        wait_until(lambda: "done" in learn.run_status.content, what="the status line")
        page.get_by_text("done").first.wait_for(timeout=60_000)
        page.screenshot(path=str(tmp_path / "learn_done.png"))
        page.close()


def test_a_psm_trained_in_the_browser_is_listed_over_rest(browser, studio_settings,
                                                          tmp_path: Path) -> None:
    app = create_app(studio_settings)
    with TestClient(app) as client:
        studio = app.state.studio
        page = _open(browser, studio, 1)
        open_tab(page, "Models")
        models = studio.models_tab
        models.action.value, models.kind.value = "pour", "psm"
        page.get_by_role("button", name="Train from labelled recordings").click()
        wait_until(lambda: len(client.get("/api/models").json()) == 1, what="the model")
        model = client.get("/api/models").json()[0]
        assert (model["kind"], model["action"]) == ("psm", "pour")
        assert sorted(model["recordings"]) == ["milk-00", "peg-00"]
        wait_until(lambda: models.bars.image.shape[1] > 200, what="the PSM bars drawn")
        models.kind.value = "aldmp"
        page.get_by_role("button", name="Train from labelled recordings").click()
        wait_until(lambda: models.speed.visible, what="the AL-DMP speed profile")
        page.get_by_text("AL-DMP speed profile").wait_for(timeout=60_000)
        page.screenshot(path=str(tmp_path / "models.png"))
        page.close()
