"""Chromium: labelling on the Label tab's timeline with the mouse, undo and redo, two bars.

The mouse goes to the pixel of a frame and a row computed here from the chart's plot area and
the timeline's fixed scales (x: frame k at k / (T - 1) of the width; y: row r at
(hi - r) / (hi - lo) of the height from the top); what is stored is read back over REST.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from core.io import save_recording
from server.app import create_app
from server.studio.charts import COLORS
from server.studio.label_timeline import TITLE, y_range
from tests.browser.conftest import focus_scene, open_studio, open_tab, press_until, wait_until
from tests.server.conftest import make_recording

FRAMES = 90

_PIXEL_JS = """([x, y]) => {
  const root = [...document.querySelectorAll(".uplot")].find(
      (r) => r.querySelector(".u-title")?.textContent === TITLE);
  const canvas = root.querySelector("canvas");
  const r = canvas.getBoundingClientRect();
  const s = canvas.width / r.width;
  const d = canvas.getContext("2d").getImageData(Math.round((x - r.left) * s),
                                                 Math.round((y - r.top) * s), 1, 1).data;
  return [d[0], d[1], d[2]];
}""".replace("TITLE", repr(TITLE))


@pytest.fixture
def label_settings(settings, tmp_path: Path):
    root = tmp_path / "recordings"
    save_recording(root, make_recording("milk-00", "milk", frames=FRAMES, seed=0))
    return settings.replace(recordings_dir=root)


def _segments(client: TestClient, rid: str) -> list[dict]:
    return client.get(f"/api/recordings/{rid}/labels").json()["segments"]


class Timeline:
    """Pixels of frames and rows on the timeline's plot area."""

    def __init__(self, page, n_actions: int) -> None:
        chart = page.locator(".uplot").filter(has=page.locator(".u-title", has_text=TITLE))
        chart.wait_for()
        box = chart.locator(".u-over").bounding_box()
        assert box is not None
        self.page, self.box, self.range = page, box, y_range(n_actions)

    def x(self, frame: int) -> float:
        return self.box["x"] + self.box["width"] * frame / (FRAMES - 1)

    def y(self, row: float) -> float:
        lo, hi = self.range
        return self.box["y"] + self.box["height"] * (hi - row) / (hi - lo)

    def drag(self, row: int, f0: int, f1: int) -> None:
        m = self.page.mouse
        m.move(self.x(f0), self.y(row))
        m.down()
        m.move(self.x((f0 + f1) // 2), self.y(row), steps=4)
        m.move(self.x(f1), self.y(row), steps=4)
        m.up()

    def pixel(self, row: int, frame: int) -> tuple[int, ...]:
        return tuple(self.page.evaluate(_PIXEL_JS, [self.x(frame), self.y(row)]))


def _rgb(hex_colour: str) -> tuple[int, ...]:
    return tuple(int(hex_colour[i:i + 2], 16) for i in (1, 3, 5))


def test_a_drag_labels_undo_removes_redo_restores_and_two_segments_are_two_bars(
        browser, label_settings, tmp_path: Path) -> None:
    app = create_app(label_settings)
    with TestClient(app) as client:
        assert client.put("/api/recordings/milk-00/labels",
                          json={"segments": []}).status_code == 200
        studio = app.state.studio
        page = open_studio(browser, studio)
        open_tab(page, "Label")
        studio.select("milk-00")
        tab = studio.label_tab
        wait_until(lambda: tab.rec is not None and tab.rec.id == "milk-00" and not tab.segments,
                   what="milk-00 in the Label tab")
        page.get_by_text("click to seek").wait_for()
        pour = tab.actions.index("pour")
        line = Timeline(page, len(tab.actions))

        line.page.mouse.click(line.x(50), line.y(pour))  # a click seeks
        wait_until(lambda: studio.playback.frame == 50 and tab.slider.value == 50,
                   what="the cursor at frame 50")

        line.drag(pour, 10, 30)
        first = {"action": "pour", "start": 10, "end": 31}
        wait_until(lambda: _segments(client, "milk-00") == [first], what="the dragged segment")
        page.screenshot(path=str(tmp_path / "dragged.png"))

        focus_scene(page)  # the canvas, away from any input
        press_until(page, "Control+z", lambda: _segments(client, "milk-00") == [],
                    what="undo over REST")
        press_until(page, "Control+y", lambda: _segments(client, "milk-00") == [first],
                    what="redo over REST")

        line.drag(pour, 70, 60)  # right to left: the same segment as left to right
        second = {"action": "pour", "start": 60, "end": 71}
        wait_until(lambda: _segments(client, "milk-00") == [first, second],
                   what="the second segment")
        colour = _rgb(COLORS[pour % len(COLORS)])

        def drawn() -> list[bool]:
            return [line.pixel(pour, f) == colour for f in (20, 45, 65)]

        wait_until(lambda: drawn() == [True, False, True], timeout=30,
                   what=f"two bars and a gap, drawn {drawn()}")
        page.screenshot(path=str(tmp_path / "two_bars.png"))

        line.drag(pour, 20, 40)  # pressed inside the first: moved by 20 frames
        moved = {"action": "pour", "start": 30, "end": 51}
        wait_until(lambda: _segments(client, "milk-00") == [moved, second], what="the move")

        # B begins a segment of the picked action (pour, the dragged row's) and N ends it,
        # both frames included; at 6 frames it is too short for a PSM and a PHMM: a warning
        focus_scene(page)
        studio.playback.seek(80)
        press_until(page, "b", lambda: tab.begun == 80, what="a segment begun at frame 80")
        studio.playback.seek(85)
        short = {"action": "pour", "start": 80, "end": 86}
        press_until(page, "n", lambda: _segments(client, "milk-00") == [moved, second, short],
                    what="the B...N segment")
        page.get_by_text("Too short to train on").wait_for()
        assert "pour [80, 86) (6)" in page.inner_text("body")
        page.screenshot(path=str(tmp_path / "short.png"))
        page.close()


def test_labels_exported_from_the_tab_import_back_through_its_upload_button(
        browser, label_settings, tmp_path: Path) -> None:
    labels = [{"action": "pour", "start": 5, "end": 25}, {"action": "pour", "start": 40, "end": 60},
              {"action": "reach", "start": 0, "end": 12}]
    app = create_app(label_settings)
    with TestClient(app) as client:
        client.put("/api/recordings/milk-00/labels", json={"segments": labels})
        stored = _segments(client, "milk-00")
        studio = app.state.studio
        page = open_studio(browser, studio, accept_downloads=True)
        open_tab(page, "Label")
        studio.select("milk-00")
        tab = studio.label_tab
        wait_until(lambda: [s.to_json() for s in tab.segments] == stored, what="the labels")
        page.get_by_text("Export / import").click()
        with page.expect_download() as download:
            page.get_by_role("button", name="CSV", exact=True).click()
        saved = tmp_path / download.value.suggested_filename
        download.value.save_as(saved)
        assert saved.name == "milk-00-labels.csv"
        assert saved.read_text().splitlines()[0] == "action,start,end"
        client.put("/api/recordings/milk-00/labels", json={"segments": []})
        wait_until(lambda: tab.segments == [], what="the labels cleared over REST")
        page.locator(f"#file_upload_{tab.upload._impl.uuid}").set_input_files(str(saved))
        wait_until(lambda: _segments(client, "milk-00") == stored, what="the imported labels")
        page.get_by_text("Imported 3 segments").wait_for()
        page.screenshot(path=str(tmp_path / "imported.png"))
        page.close()
