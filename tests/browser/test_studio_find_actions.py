"""Chromium: "Find actions" draws suggested segments; accepting one with a key stores a label."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from fastapi.testclient import TestClient

from server.app import create_app
from tests.browser.conftest import focus_scene, open_studio, open_tab, press_until, wait_until
from tests.server import tea


def _segments(client: TestClient, rid: str) -> list[dict]:
    return client.get(f"/api/recordings/{rid}/labels").json()["segments"]


def test_found_actions_are_drawn_and_an_accepted_one_is_a_label(browser, settings,
                                                                tmp_path: Path) -> None:
    app = create_app(settings)
    with TestClient(app) as client:
        test_id, truth, _, _ = tea.teach(client)
        studio = app.state.studio
        page = open_studio(browser, studio)
        page.get_by_role("tab", name="Label").wait_for(timeout=60_000)
        open_tab(page, "Label")
        studio.select(test_id)
        tab = studio.label_tab
        wait_until(lambda: tab.rec is not None and tab.rec.id == test_id, what="the recording")
        assert _segments(client, test_id) == []
        page.get_by_role("button", name="Find actions").click()
        page.get_by_text("2 suggested").wait_for(timeout=60_000)
        # drawn apart from the labels: a dashed series each, between the label rows
        suggested = [np.asarray(d) for d, s in zip(tab.timeline.data[1:-1],
                                                   tab.timeline.series[1:-1], strict=True)
                     if s["label"].startswith("suggested ")]
        assert len(suggested) == 2 == len(tab.timeline.series) - 2
        for d in suggested:
            assert np.isfinite(d).sum() > 0 and (np.nanmin(d) % 1) > 0.2  # off a label row
        page.screenshot(path=str(tmp_path / "suggested.png"))
        first = tab.panel.suggestions.chosen()
        assert first is not None
        focus_scene(page)  # the canvas, away from any input
        expected = first.segment.to_json()
        press_until(page, "a", lambda: _segments(client, test_id) == [expected],
                    what="the label over REST")
        planted = next(s for s in truth if s["action"] == expected["action"])
        overlap = min(planted["end"], expected["end"]) - max(planted["start"], expected["start"])
        assert overlap > 0.8 * (planted["end"] - planted["start"])
        page.get_by_text("1 suggested").wait_for(timeout=60_000)
        press_until(page, "x", lambda: tab.panel.suggestions.chosen() is None,  # reject the other
                    what="the other suggestion rejected")
        page.get_by_text("No suggestion left").wait_for(timeout=60_000)
        assert _segments(client, test_id) == [expected]
        page.screenshot(path=str(tmp_path / "accepted.png"))
        page.close()
