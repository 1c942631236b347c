"""Chromium: the Models tab keeps up with the store and labels its confusion matrix held-out.

A PSM trained over REST (``POST /api/models``) must be listed on the page within 2 s (the
studio's sync runs about once a second). Once PSMs of the task's three actions are stored, the
confusion folder, titled as held-out, shows a matrix scored on recordings the tab's PSMs were
not trained on; its note names them, and they are not among those trained on.
"""

from __future__ import annotations

import time
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from core.io import save_recording
from server.app import create_app
from server.studio.models_tab import CONFUSION_TITLE
from tests.browser.conftest import open_studio, open_tab, wait_until
from tests.server.conftest import make_recording

IDS = [f"milk-{i:02d}" for i in range(4)]


@pytest.fixture
def models_settings(settings, tmp_path: Path):
    root = tmp_path / "recordings"
    for i, rid in enumerate(IDS):
        save_recording(root, make_recording(rid, "milk", frames=60, seed=i, video=False))
    return settings.replace(recordings_dir=root)


def test_a_rest_model_is_listed_within_2_s_and_the_confusion_is_held_out(
        browser, models_settings, tmp_path: Path) -> None:
    app = create_app(models_settings)
    with TestClient(app) as client:
        studio = app.state.studio
        page = open_studio(browser, studio)
        open_tab(page, "Models")
        page.get_by_text("No models yet.").wait_for(timeout=60_000)

        r = client.post("/api/models", json={"kind": "psm", "action": "pour", "recordings": IDS})
        assert r.status_code == 201, r.text
        t0 = time.monotonic()
        page.get_by_text(r.json()["id"]).wait_for(timeout=2_000)
        assert time.monotonic() - t0 <= 2.0

        for action in ("reach", "withdraw"):
            assert client.post("/api/models", json={"kind": "psm", "action": action,
                                                    "recordings": IDS}).status_code == 201
        tab = studio.models_tab
        wait_until(lambda: tab.held_out is not None and len(tab.held_out.actions) == 3,
                   what="the held-out confusion of three PSMs")
        result = tab.held_out
        assert set(result.test_ids).isdisjoint(result.train_ids) and result.test_ids
        folder = page.get_by_text(CONFUSION_TITLE)
        assert "held-out" in CONFUSION_TITLE
        folder.scroll_into_view_if_needed()
        folder.click()  # open the folder
        note = page.get_by_text("held out, seed")
        note.wait_for(timeout=60_000)
        assert all(rid in note.inner_text() for rid in result.test_ids)
        assert not any(rid in note.inner_text() for rid in result.train_ids)
        note.scroll_into_view_if_needed()
        page.screenshot(path=str(tmp_path / "held_out_confusion.png"))
        page.close()
