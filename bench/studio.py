"""A new user's first visit to the studio, in Chromium, timed step by step.

The server runs in this process (the app ``make serve`` runs, on uvicorn, with the first-start
data build into a fresh folder), so that the bench can read the studio's chart handles after
the browser drove them. Steps: serve (until ``/api/health`` answers), open the studio, wait for
the first recording (and the first kitchen recording), play it, train a PSM and a PHMM with
the Models tab's button, start a run of every experiment over REST (the 202 time of each; the
humanoid and kitchen runs are cancelled at once), let the via-point and liquid runs finish, and
compare them in the Learn tab (the liquid run's id put into its "Compared runs" field). The
first recording's time is taken by a poller of ``GET /api/recordings`` that starts when the
health check answers, beside the browser's start. Each step that raises is counted in
``steps_failed``; screenshots go to ``--out``.

A chart has a finite scale when its y range as uPlot takes it is finite: a fixed range with
finite ends, or, for an automatic one, the min and max of the data of its y series (uPlot's
autoscale reads NaN as a value, which is the bug this counts). ``label_drag_ms`` is the time
from releasing the mouse after a drag on the Label tab's timeline (a new segment of an action,
over frames that action leaves free, in the recording the playback shows) to
``GET /api/recordings/{id}/labels`` returning it; the labels are put back afterwards, so the
training steps see the data's own.

Last line: ``{"bench": "studio", "first_recording_s", "first_kitchen_recording_s",
"label_drag_ms", "train_psm_ms", "train_phmm_ms", "run_202_ms", "run_202_ms_each",
"charts_with_finite_scales", "charts", "steps_failed", ...}``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import re
import socket
import sys
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

os.environ.setdefault("MUJOCO_GL", "egl")
ROOT = Path(__file__).resolve().parents[1]
# the repository's packages, never bench/ itself (a bench script could shadow a package)
sys.path[:] = [str(ROOT)] + [p for p in sys.path
                             if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import httpx  # noqa: E402
import numpy as np  # noqa: E402
import uvicorn  # noqa: E402
from playwright.sync_api import sync_playwright  # noqa: E402

from server.app import create_app  # noqa: E402
from server.config import Settings  # noqa: E402
from server.studio.label_timeline import TITLE, y_range  # noqa: E402

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--enable-unsafe-swiftshader"]
VIEWPORT = {"width": 1500, "height": 950}
RUNS: dict[str, dict[str, Any]] = {  # small runs: seconds to a few minutes on 2 loaded cores
    "via-point": {"series": 2, "learner.iterations": 15, "learner.rollouts_per_iteration": 4,
                  "learner.n_best": 4},
    "liquid": {"trials": 1, "learner.iterations": 8},
    "humanoid": {"learner.iterations": 2},
    "kitchen": {},
}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _wait(predicate: Callable[[], bool], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.2)
    raise TimeoutError(f"{what}: not within {timeout:.0f} s")


class Steps:
    """Times named steps; a step that raises is recorded as failed and the visit goes on."""

    def __init__(self) -> None:
        self.rows: list[tuple[str, float, bool, str]] = []

    @contextlib.contextmanager
    def step(self, name: str) -> Iterator[dict[str, str]]:
        note: dict[str, str] = {}
        t = time.perf_counter()
        try:
            yield note
        except Exception as exc:  # a failed step is a figure of the bench, not its end
            traceback.print_exc(file=sys.stderr)
            self.rows.append((name, (time.perf_counter() - t) * 1e3, False,
                              f"{type(exc).__name__}: {exc}"[:90]))
            return
        self.rows.append((name, (time.perf_counter() - t) * 1e3, True, note.get("note", "")))

    @property
    def failed(self) -> int:
        return sum(not ok for _, _, ok, _ in self.rows)


def _click(page, locator) -> None:
    """Click at the element's centre (viser's dock tabs and buttons take pointer events)."""
    locator.wait_for(timeout=90_000)
    box = locator.bounding_box(timeout=90_000)
    page.mouse.click(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)


def _tab(page, name: str) -> None:
    tab = page.get_by_role("tab", name=name)
    _click(page, tab)
    _wait(lambda: tab.get_attribute("aria-selected", timeout=90_000) == "true", 60,
          f"the {name} tab")


def chart_finite(handle) -> bool:
    """Whether uPlot's y range of a chart handle is finite (see the module's docstring)."""
    scale = (handle.scales or {}).get("y")
    if scale is not None and scale.get("auto") is False and scale.get("range") is not None:
        lo, hi = scale["range"]
        return bool(np.isfinite([lo, hi]).all() and lo < hi)
    on_y = [np.asarray(d, float) for d, s in zip(handle.data[1:], handle.series[1:],
                                                 strict=False)
            if s.get("scale", "y") == "y"]
    values = np.concatenate(on_y) if on_y else np.zeros(0)
    return bool(values.size) and bool(np.isfinite([values.min(), values.max()]).all())


def _charts(studio) -> list[tuple[str, Any]]:
    out = [("events", studio.playback.events_chart), ("hand path", studio.playback.traj_chart),
           ("label timeline", studio.label_tab.timeline),
           ("learning curves", studio.learn_tab.chart)]
    for name, h in (("AL-DMP speed", studio.models_tab.speed),
                    ("speed profiles", studio.learn_tab.profiles)):
        if h.visible:
            out.append((name, h))
    return out


def _free_span(segments: list[dict], action: str, frames: int, length: int
               ) -> tuple[int, int] | None:
    """The first ``length`` frames ``action`` leaves free, with a margin to its segments'
    ends (a press near an end takes that end), as (first, last) frame; None: no such span."""
    margin = frames // 50 + 2
    taken = np.zeros(frames, bool)
    for s in segments:
        if s["action"] == action:
            taken[max(0, s["start"] - margin):s["end"] + margin] = True
    for k in range(0, frames - length):
        if not taken[k:k + length].any():
            return k, k + length - 1
    return None


def label_by_drag(page, studio, api: httpx.Client, shot: Path) -> float:
    """Drag a new segment on the Label tab's timeline; ms from the release to REST seeing it."""
    tab, rec = studio.label_tab, studio.playback.rec
    if rec is None or tab.rec is not rec:
        raise RuntimeError("no recording in the Label tab")
    _tab(page, "Label")
    url = f"/api/recordings/{rec.id}/labels"
    before = api.get(url).json()["segments"]
    action = tab.actions[0]
    span = _free_span(before, action, rec.frame_count, max(12, rec.frame_count // 10))
    if span is None:
        raise RuntimeError(f"{action!r} leaves no free span in {rec.id}")
    chart = page.locator(".uplot").filter(has=page.locator(".u-title", has_text=TITLE))
    chart.locator(".u-over").wait_for(timeout=90_000)
    page.wait_for_timeout(500)  # the tab's panel settles
    box = chart.locator(".u-over").bounding_box(timeout=90_000)
    if box is None:
        raise RuntimeError("the label timeline is not on the page")
    lo, hi = y_range(len(tab.actions))
    y = box["y"] + box["height"] * hi / (hi - lo)  # row 0
    xs = [box["x"] + box["width"] * f / (rec.frame_count - 1) for f in span]
    page.mouse.move(xs[0], y)
    page.mouse.down()
    page.mouse.move(xs[1], y, steps=6)
    page.mouse.up()
    t = time.perf_counter()
    def stored() -> bool:  # the mouse lands on whole pixels: a frame either side counts
        return any(s["action"] == action and abs(s["start"] - span[0]) <= 1 and
                   abs(s["end"] - span[1] - 1) <= 1 for s in api.get(url).json()["segments"])

    while not stored():  # polled every 10 ms (``_wait``'s 200 ms would be the figure)
        if time.perf_counter() - t > 60:
            raise TimeoutError(f"{action} [{span[0]}, {span[1] + 1}) not over REST in 60 s")
        time.sleep(0.01)
    ms = (time.perf_counter() - t) * 1e3
    page.wait_for_timeout(500)
    page.screenshot(path=str(shot))
    api.put(url, json={"segments": before})
    _wait(lambda: [s.to_json() for s in tab.segments] == api.get(url).json()["segments"], 30,
          "the Label tab to show the labels put back")
    return ms


def visit(args: argparse.Namespace) -> dict[str, Any]:
    data = Path(args.data or tempfile.mkdtemp(prefix="bench-studio-"))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    settings = Settings(port=_free_port(), studio_port=_free_port(), data_dir=data / "data",
                        recordings_dir=data / "recordings", build_data=True,
                        max_concurrent_runs=2)
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=settings.port,
                                           log_level="warning"))
    steps, fig = Steps(), {"first_recording_s": None, "first_kitchen_recording_s": None,
                           "train_psm_ms": None, "train_phmm_ms": None, "run_202_ms": None,
                           "label_drag_ms": None, "kitchen_reads_library": None,
                           "kitchen_data_wait_s": None}
    each: dict[str, float] = {}
    api = httpx.Client(base_url=f"http://127.0.0.1:{settings.port}", timeout=60)
    t_start = time.perf_counter()
    threading.Thread(target=server.run, daemon=True).start()
    with steps.step("serve: /api/health answers"):
        _wait(lambda: _ok(api, "/api/health"), 120, "the health check")
    t0 = time.perf_counter()
    first: dict[str, float | None] = {"t": None}  # when the listing first holds a recording

    def watch() -> None:
        while first["t"] is None and time.perf_counter() - t0 < 600:
            with contextlib.suppress(httpx.HTTPError):
                if _total(api) > 0:
                    first["t"] = time.perf_counter()
            time.sleep(0.1)

    threading.Thread(target=watch, daemon=True).start()
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        page = browser.new_page(viewport=VIEWPORT)
        studio = app.state.studio
        with steps.step("open the landing page and the studio"):
            page.goto(f"http://127.0.0.1:{settings.port}/")
            page.get_by_text(re.compile("demonstration data")).wait_for(timeout=60_000)
            page.screenshot(path=str(out / "01_landing.png"))
            page.goto(studio.url)
            _wait(lambda: len(studio.server.get_clients()) >= 1, 90, "the studio's websocket")
            _tab(page, "Library")
        with steps.step("wait for the first recording") as note:
            _wait(lambda: first["t"] is not None, 120, "a recording listed")
            fig["first_recording_s"] = round(first["t"] - t0, 2)
            page.screenshot(path=str(out / "02_first_recording.png"))
            note["note"] = api.get("/api/recordings?limit=1").json()["items"][0]["id"]
        with steps.step("wait for the first kitchen recording"):
            _wait(lambda: _has(api, "milk-000"), args.kitchen_timeout, "milk-000")
            fig["first_kitchen_recording_s"] = round(time.perf_counter() - t0, 2)
        with steps.step("play milk-000"):
            studio.library_tab.select("milk-000")
            _wait(lambda: studio.playback.rec is not None and
                  studio.playback.rec.id == "milk-000", 60, "milk-000 loaded")
            _click(page, page.get_by_role("button", name="Play"))
            _wait(lambda: studio.playback.frame > 5, 60, "the frame to advance")
            page.screenshot(path=str(out / "03_playing.png"))
        with steps.step("label by drag on the timeline") as note:
            if studio.playback.rec is None:  # no kitchen recording yet: the first listed
                studio.library_tab.select(api.get("/api/recordings?limit=1").json()[
                    "items"][0]["id"])
                _wait(lambda: studio.playback.rec is not None, 60, "a recording loaded")
            fig["label_drag_ms"] = round(label_by_drag(page, studio, api,
                                                       out / "03b_label_drag.png"), 1)
            note["note"] = studio.status_line.content[5:85]
        for kind in ("psm", "phmm"):
            with steps.step(f"train a {kind.upper()} in the Models tab") as note:
                _tab(page, "Models")
                before = len(api.get("/api/models").json())
                tab = studio.models_tab
                tab.action.value, tab.kind.value = "reach", kind
                t = time.perf_counter()
                _click(page, page.get_by_role("button", name="Train from labelled recordings"))
                _wait(lambda b=before: len(api.get("/api/models").json()) > b, 300,
                      f"the {kind} listed")
                fig[f"train_{kind}_ms"] = round((time.perf_counter() - t) * 1e3, 1)
                note["note"] = studio.status_line.content[:80]
                page.screenshot(path=str(out / f"04_{kind}.png"))
        ids: dict[str, str] = {}
        with steps.step("start a run of every experiment (202 each)") as note:
            for name, config in RUNS.items():
                t = time.perf_counter()
                r = api.post("/api/runs", json={"experiment": name, "config": config})
                each[name] = round((time.perf_counter() - t) * 1e3, 1)
                if r.status_code != 202:
                    raise RuntimeError(f"{name}: {r.status_code} {r.text[:200]}")
                ids[name] = r.json()["id"]
            kitchen = api.get(f"/api/runs/{ids['kitchen']}").json()["config"]
            for name in ("humanoid", "kitchen"):
                api.delete(f"/api/runs/{ids[name]}")
            fig["run_202_ms"] = max(each.values())
            fig["kitchen_reads_library"] = (
                Path(kitchen["recordings_dir"]) == settings.recordings_path.resolve())
            fig["kitchen_data_wait_s"] = kitchen.get("data_wait_s")
            note["note"] = ", ".join(f"{k} {v:.0f} ms" for k, v in each.items())
        with steps.step("via-point and liquid runs to done"):
            for name in ("via-point", "liquid"):
                _wait(lambda n=name: api.get(f"/api/runs/{ids[n]}").json()["status"] in
                      ("done", "failed", "cancelled"), args.run_timeout, f"the {name} run")
                status = api.get(f"/api/runs/{ids[name]}").json()["status"]
                if status != "done":
                    raise RuntimeError(f"the {name} run ended {status}")
        with steps.step("compare them in the Learn tab"):
            _tab(page, "Learn")
            learn = studio.learn_tab
            learn.run.value = f"{ids['via-point']} · via-point"
            _wait(lambda: learn.run_id == ids["via-point"], 60, "the via-point run shown")
            learn.compare([ids["liquid"]])  # the "Compared runs" field, set as typing does
            _wait(lambda: any(ids["liquid"] in s["label"] for s in learn.chart.series), 60,
                  "the liquid run overlaid")
            page.wait_for_timeout(1500)
            page.screenshot(path=str(out / "05_compare.png"))
        charts = _charts(studio)
        finite = [name for name, h in charts if chart_finite(h)]
        browser.close()
    server.should_exit = True
    time.sleep(1.0)
    return {**fig, "each": each, "charts": charts, "finite": finite, "steps": steps,
            "total_s": time.perf_counter() - t_start}


def _ok(api: httpx.Client, path: str) -> bool:
    try:
        return api.get(path).status_code == 200
    except httpx.HTTPError:
        return False


def _total(api: httpx.Client) -> int:
    return int(api.get("/api/recordings?limit=1").json()["total"])


def _has(api: httpx.Client, rid: str) -> bool:
    return api.get(f"/api/recordings/{rid}").status_code == 200


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="/tmp/bench_studio", help="screenshots")
    ap.add_argument("--data", default=None, help="data folder (default: a fresh temp folder)")
    ap.add_argument("--kitchen-timeout", type=float, default=900.0,
                    help="how long to wait for the first kitchen recording [s]")
    ap.add_argument("--run-timeout", type=float, default=600.0, help="per run [s]")
    ap.add_argument("--quick", action="store_true", help="shorter waits (same steps)")
    args = ap.parse_args()
    if args.quick:
        args.kitchen_timeout, args.run_timeout = min(args.kitchen_timeout, 300.0), 300.0
    res = visit(args)
    print(f"{'step':<48} {'ms':>10}  ok  note")
    for name, ms, ok, note in res["steps"].rows:
        print(f"{name:<48} {ms:>10.0f}  {'yes' if ok else 'NO ':<3} {note}")
    print(f"charts: {len(res['finite'])} of {len(res['charts'])} with finite y scales "
          f"({', '.join(n for n, _ in res['charts'])})")
    print(json.dumps({
        "bench": "studio", "quick": args.quick,
        "first_recording_s": res["first_recording_s"],
        "first_kitchen_recording_s": res["first_kitchen_recording_s"],
        "label_drag_ms": res["label_drag_ms"], "train_psm_ms": res["train_psm_ms"],
        "train_phmm_ms": res["train_phmm_ms"], "run_202_ms": res["run_202_ms"],
        "run_202_ms_each": res["each"], "kitchen_reads_library": res["kitchen_reads_library"],
        "kitchen_data_wait_s": res["kitchen_data_wait_s"],
        "charts_with_finite_scales": len(res["finite"]),
        "charts": len(res["charts"]), "steps_failed": res["steps"].failed,
        "steps": len(res["steps"].rows), "total_s": round(res["total_s"], 1),
        "load_1min": round(os.getloadavg()[0], 1),
    }))


if __name__ == "__main__":
    main()
