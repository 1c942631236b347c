"""Chromium: runs started over REST are listed, replayed and compared in the Learn tab.

A via-point run and a liquid run are started over REST (no ``replay_every`` given, a third
with replays switched off). The Learn tab lists them in its runs table with their config; the
via-point run, shown, replays its arm in 3-D; the liquid run overlaid on it draws a line of its
own, against rollouts too, on a finite y scale with titled axes. The liquid run shown alone
(a linear y axis, the case whose NaN gaps used to leave uPlot's scale at [NaN, NaN]) leaves
every chart of the studio on a finite y scale, and Chromium draws its line: the chart's canvas
holds pixels of the line's colour. Showing the run without replays clears the replay and its
words.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.io import save_recording
from server.app import create_app
from server.studio.charts import COLORS
from tests.browser.conftest import open_studio, open_tab, wait_until
from tests.server.conftest import make_recording

VIA = {"series": 2, "learner.iterations": 10, "learner.rollouts_per_iteration": 4,
       "learner.n_best": 4}
LIQUID = {"trials": 1, "learner.iterations": 6}


@pytest.fixture
def studio_settings(settings, tmp_path: Path):
    root = tmp_path / "recordings"
    save_recording(root, make_recording("milk-00", "milk", frames=30, seed=0))
    return settings.replace(recordings_dir=root, max_concurrent_runs=2)


def _finite_scale(chart) -> bool:
    lo, hi = chart.scales["y"]["range"]
    return bool(np.isfinite([lo, hi]).all() and lo < hi)


def _every_chart(studio) -> dict[str, object]:
    charts = {"events": studio.playback.events_chart, "hand path": studio.playback.traj_chart,
              "timeline": studio.label_tab.timeline, "learning": studio.learn_tab.chart}
    for name, h in (("speed", studio.models_tab.speed), ("profiles", studio.learn_tab.profiles)):
        if h.visible:
            charts[name] = h
    return charts


_PIXELS_JS = """([title, rgb]) => {
  const root = [...document.querySelectorAll(".uplot")].find(
      (r) => r.querySelector(".u-title")?.textContent === title);
  if (!root) return 0;  // not drawn (yet) under that title
  const canvas = root.querySelector("canvas");
  const d = canvas.getContext("2d").getImageData(0, 0, canvas.width, canvas.height).data;
  let n = 0;
  for (let i = 0; i < d.length; i += 4)
    if (Math.abs(d[i] - rgb[0]) + Math.abs(d[i + 1] - rgb[1]) + Math.abs(d[i + 2] - rgb[2]) < 40)
      n++;
  return n;
}"""


def test_runs_from_rest_replay_and_compare_in_the_learn_tab(browser, studio_settings,
                                                            tmp_path: Path) -> None:
    app = create_app(studio_settings)
    with TestClient(app) as client:
        studio = app.state.studio
        learn = studio.learn_tab
        page = open_studio(browser, studio)
        open_tab(page, "Learn")
        via = client.post("/api/runs", json={"experiment": "via-point", "config": VIA}).json()
        liquid = client.post("/api/runs", json={"experiment": "liquid", "config": LIQUID}).json()
        quiet = client.post("/api/runs", json={"experiment": "via-point",
                                               "config": {**VIA, "series": 1,
                                                          "replay_every": 0}}).json()
        for run in (via, liquid, quiet):
            wait_until(lambda r=run: client.get(f"/api/runs/{r['id']}").json()["status"]
                       == "done", timeout=240, what=f"run {run['id']} to finish")
        wait_until(lambda: all(r["id"] in learn.runs_table.content
                               for r in (via, liquid, quiet)), what="the runs table")
        assert "pi2/directed, series=2, iterations=10" in learn.runs_table.content

        learn.run.value = f"{via['id']} · via-point"
        wait_until(lambda: learn.replay.replay is not None and via["id"] in
                   learn.replay_info.content, what="the REST run's replay")
        learn.compare([liquid["id"]])
        wait_until(lambda: any(liquid["id"] in s["label"] for s in learn.chart.series),
                   what="the liquid run overlaid")
        labels = [s["label"] for s in learn.chart.series]
        assert any(label.startswith(f"{via['id']} · directed (n=2)") for label in labels)
        assert not any("std" in label for label in labels)
        assert _finite_scale(learn.chart)
        assert learn.chart.axes[1]["label"].startswith("cost_mean: cost")
        page.get_by_text(re.compile(rf"{via['id']} via-point: done")).wait_for(timeout=60_000)
        page.get_by_text("Runs", exact=True).first.scroll_into_view_if_needed()
        page.screenshot(path=str(tmp_path / "compare_iteration.png"))

        learn.x_axis.value = "rollouts"
        learn.smoothing.value = 0.5
        wait_until(lambda: learn.chart.axes[0]["label"].startswith("rollouts"),
                   what="the rollouts axis")
        assert _finite_scale(learn.chart) and len(learn.chart.data) >= 4
        learn.mode.value = "every series"
        wait_until(lambda: sum(via["id"] in s["label"] for s in learn.chart.series) == 4,
                   what="two methods x two series of the via-point run")
        page.wait_for_timeout(500)
        page.screenshot(path=str(tmp_path / "compare_rollouts_series.png"))

        learn.mode.value = learn.mode.options[0]
        learn.compare([])
        learn.x_axis.value = "iteration"
        learn.run.value = f"{liquid['id']} · liquid"
        wait_until(lambda: learn.run_id == liquid["id"] and len(learn.chart.series) >= 2 and
                   not any(via["id"] in s["label"] for s in learn.chart.series),
                   what="the liquid run alone")
        unscaled = [n for n, h in _every_chart(studio).items()
                    if h.scales.get("y") is not None and not _finite_scale(h)]
        assert not unscaled, f"charts without a finite y scale: {unscaled}"
        assert not learn.chart.scales["y"].get("distr") == 3  # linear: the case that broke
        x_range = learn.chart.scales["x"]["range"]  # the liquid run's, not the last chart's
        assert x_range[1] == float(np.max(learn.chart.data[0])), x_range
        colour = [int(COLORS[0][i:i + 2], 16) for i in (1, 3, 5)]
        wait_until(lambda: page.evaluate(_PIXELS_JS, [learn.chart.title, colour]) > 30,
                   timeout=30, what=f"the liquid run's line drawn in {learn.chart.title!r}")
        page.locator(".uplot").filter(has=page.locator(
            ".u-title", has_text=learn.chart.title)).scroll_into_view_if_needed()
        page.screenshot(path=str(tmp_path / "liquid_alone.png"))

        learn.run.value = f"{quiet['id']} · via-point"
        wait_until(lambda: learn.replay.replay is None, what="the replay cleared")
        assert learn.replay_info.content == f"Run {quiet['id']} sent no replay."
        page.close()
