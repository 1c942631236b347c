"""The Label tab's timeline: one bar per segment, and the mouse on it (click seeks, drag edits).

**Bars.** uPlot leaves a gap only at ``null``; viser sends NaN (its arrays are Float64Array),
which uPlot joins over, so two segments of one action on one series would draw as one bar.
Every segment (and every suggestion) is therefore its own series: NaN except over its frames.
Segment ``[s, e)`` draws from frame ``s`` to frame ``e - 1`` on its action's row; suggestions
draw dashed, :data:`~server.studio.suggestions.ROW_OFFSET` below.

**Mouse.** viser's uPlot sends no pointer events to Python. A script sent to every client
(viser's ``RunJavascriptMessage``, as :mod:`server.studio.keyboard` does) listens for presses
on the plot area of the chart titled :data:`TITLE`, draws the dragged span while the button is
held, and on release sends the press and release points, as fractions of the plot area, as the
value of a hidden text input (the GUI update message viser's own inputs send). The x and y
scales are fixed here (:func:`scales`), so :func:`read_gesture` maps fractions to frames and
rows without the browser.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import viser
from viser import _messages, uplot

from core.errors import InvalidData
from core.io import Segment
from server.studio.charts import COLORS
from server.studio.suggestions import ROW_OFFSET, Suggestion

__all__ = ["TITLE", "Gesture", "read_gesture", "segment_rows", "bar_series", "scales",
           "y_range", "send_timeline_script"]

TITLE = "Action segments"
"""The timeline chart's title; the script finds the chart by it."""
_MAX_GESTURE_CHARS = 400

_SCRIPT = """
if (!window.__apprenticeTimeline) {
  window.__apprenticeTimeline = true;
  const TITLE = __TITLE__, UUID = __UUID__;
  let drag = null;
  const plotArea = (el) => {
    const root = el && el.closest ? el.closest(".uplot") : null;
    const title = root ? root.querySelector(".u-title") : null;
    if (!title || title.textContent !== TITLE) return null;
    const over = root.querySelector(".u-over");
    return over && over.contains(el) ? over : null;
  };
  const frac = (r, e) => [(e.clientX - r.left) / r.width, (e.clientY - r.top) / r.height];
  document.addEventListener("mousedown", (e) => {
    const over = e.button === 0 ? plotArea(e.target) : null;
    if (!over) return;
    e.preventDefault(); e.stopPropagation();  // uPlot's own drag would zoom
    const box = document.createElement("div");
    box.className = "apprentice-drag";
    box.style.cssText = "position:absolute;top:0;bottom:0;pointer-events:none;" +
      "background:rgba(31,119,180,0.25);border:1px solid #1f77b4";
    over.appendChild(box);
    const rect = over.getBoundingClientRect();  // kept: a redraw may replace the chart
    const [x, y] = frac(rect, e);
    drag = {rect, box, x0: x, y0: y, px: e.clientX, py: e.clientY};
  }, true);
  window.addEventListener("mousemove", (e) => {
    if (!drag) return;
    const [x] = frac(drag.rect, e);
    const lo = Math.max(0, Math.min(x, drag.x0)), hi = Math.min(1, Math.max(x, drag.x0));
    drag.box.style.left = (100 * lo) + "%"; drag.box.style.width = (100 * (hi - lo)) + "%";
  }, true);
  window.addEventListener("mouseup", (e) => {
    if (!drag) return;
    const d = drag; drag = null; d.box.remove();
    const [x, y] = frac(d.rect, e);
    const moved = Math.hypot(e.clientX - d.px, e.clientY - d.py) > 4;
    const value = JSON.stringify({id: Date.now() + "-" + Math.random(),
      kind: moved ? "drag" : "click", x0: d.x0, y0: d.y0, x1: x, y1: y});
    window.__viserMutable.sendMessage({type: "GuiUpdateMessage", uuid: UUID,
                                       updates: {value: value}});
  }, true);
}
"""


@dataclass(frozen=True)
class Gesture:
    """A click or a drag on the timeline, in frames and rows.

    Attributes:
        kind: ``click`` (seek) or ``drag`` (edit).
        f0: frame under the press.
        f1: frame under the release.
        row: the action row under the press (its index in the tab's action list).
    """

    kind: str
    f0: int
    f1: int
    row: int


def y_range(n_actions: int) -> tuple[float, float]:
    """The timeline's fixed y range [rows]: row i of n at y = i, its suggestions below."""
    return -0.7, max(1, n_actions) - 0.6 + ROW_OFFSET


def scales(frame_count: int, fps: float, n_actions: int) -> dict[str, uplot.Scale]:
    """Fixed x [s] and y [rows] scales, the ones :func:`read_gesture` inverts."""
    return {"x": uplot.Scale(time=False, auto=False,
                             range=(0.0, max(1, frame_count - 1) / fps)),
            "y": uplot.Scale(auto=False, range=y_range(n_actions))}


def read_gesture(value: str, frame_count: int, n_actions: int) -> Gesture:
    """The gesture in the script's message (fractions of the plot area, y from the top).

    Raises:
        InvalidData: not the script's message.
    """
    if len(value) > _MAX_GESTURE_CHARS:
        raise InvalidData(f"a timeline gesture of {len(value)} characters is too long")
    try:
        doc = json.loads(value)
        kind = str(doc["kind"])
        x0, y0, x1 = (float(doc[k]) for k in ("x0", "y0", "x1"))
    except (ValueError, KeyError, TypeError):
        raise InvalidData(f"not a timeline gesture: {value[:80]!r}") from None
    if kind not in ("click", "drag") or not all(np.isfinite((x0, y0, x1))):
        raise InvalidData(f"not a timeline gesture: {value[:80]!r}")
    last = max(1, frame_count - 1)
    lo, hi = y_range(n_actions)
    row = int(np.clip(round(hi - y0 * (hi - lo)), 0, max(0, n_actions - 1)))
    f0, f1 = (int(np.clip(round(x * last), 0, frame_count - 1)) for x in (x0, x1))
    return Gesture(kind, f0, f1, row)


def segment_rows(segments: Sequence[Segment], actions: Sequence[str], frame_count: int,
                 offset: float = 0.0) -> list[np.ndarray]:
    """One (T,) row per segment: its action's index (+ ``offset``) over its frames, else NaN.

    Segments of actions not in ``actions`` are left out.
    """
    rows = []
    for s in segments:
        if s.action in actions:
            row = np.full(frame_count, np.nan)
            row[s.start:s.end] = actions.index(s.action) + offset
            rows.append(row)
    return rows


def bar_series(segments: Sequence[Segment], suggested: Sequence[Suggestion],
               actions: Sequence[str]) -> list[uplot.Series]:
    """The series of :func:`segment_rows` (labels, then suggestions), coloured by action."""
    out = []
    for s in segments:
        if s.action in actions:
            i = actions.index(s.action)
            out.append(uplot.Series(label=f"{s.action} [{s.start}, {s.end})",
                                    stroke=COLORS[i % len(COLORS)], width=10, spanGaps=False,
                                    points=uplot.Series_Points(show=s.length == 1, size=10)))
    for g in suggested:
        s = g.segment
        if s.action in actions:
            i = actions.index(s.action)
            out.append(uplot.Series(label=f"suggested {g.name}", stroke=COLORS[i % len(COLORS)],
                                    width=5, dash=(6.0, 4.0), alpha=0.7, spanGaps=False,
                                    points=uplot.Series_Points(show=False)))
    return out


def send_timeline_script(server: viser.ViserServer, gesture_uuid: str) -> None:
    """Send every client (now and later) the script that reports clicks and drags."""
    source = _SCRIPT.replace("__TITLE__", json.dumps(TITLE)).replace(
        "__UUID__", json.dumps(gesture_uuid))
    server.scene._websock_interface.queue_message(  # how viser runs a script on clients
        _messages.RunJavascriptMessage(source=source))
