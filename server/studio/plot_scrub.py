"""Scrubbing from a time plot: press or drag on it and the shared time cursor follows.

viser's uPlot sends no pointer events to Python. As for the Label tab's timeline
(:mod:`server.studio.label_timeline`), a script sent to every client (viser's
``RunJavascriptMessage``) listens for presses on the plot area of the charts whose titles it
was given; while the button is held it sends the pointer's x, as a fraction of the plot area,
as the value of a hidden text input (at most every :data:`_SEND_MS` ms, and once more on
release). The charts' x scales are fixed to the recording's time span (:func:`x_scale`), so
:func:`read_scrub` maps the fraction to a frame without the browser: frame k of T is at
k / (T - 1) of the width.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np
import viser
from viser import _messages, uplot

from core.errors import InvalidData

__all__ = ["read_scrub", "x_scale", "send_scrub_script"]

_MAX_SCRUB_CHARS = 200
_SEND_MS = 60  # [ms] between two cursor moves while dragging

_SCRIPT = """
if (!window.__apprenticeScrub) {
  window.__apprenticeScrub = true;
  const TITLES = new Set(__TITLES__), UUID = __UUID__, EVERY = __EVERY__;
  let drag = null;
  const plotArea = (el) => {
    const root = el && el.closest ? el.closest(".uplot") : null;
    const title = root ? root.querySelector(".u-title") : null;
    if (!title || !TITLES.has(title.textContent)) return null;
    const over = root.querySelector(".u-over");
    return over && over.contains(el) ? over : null;
  };
  const send = (e, always) => {
    const now = Date.now();
    if (!always && now - drag.sent < EVERY) return;
    drag.sent = now;
    const x = Math.max(0, Math.min(1, (e.clientX - drag.rect.left) / drag.rect.width));
    const value = JSON.stringify({id: now + "-" + Math.random(), x: x});
    window.__viserMutable.sendMessage({type: "GuiUpdateMessage", uuid: UUID,
                                       updates: {value: value}});
  };
  document.addEventListener("mousedown", (e) => {
    const over = e.button === 0 ? plotArea(e.target) : null;
    if (!over) return;
    e.preventDefault(); e.stopPropagation();  // uPlot's own drag would zoom
    drag = {rect: over.getBoundingClientRect(), sent: 0};  // kept: a redraw may replace it
    send(e, true);
  }, true);
  window.addEventListener("mousemove", (e) => { if (drag) send(e, false); }, true);
  window.addEventListener("mouseup", (e) => {
    if (!drag) return;
    send(e, true);
    drag = null;
  }, true);
}
"""


def x_scale(frame_count: int, fps: float) -> uplot.Scale:
    """The fixed x scale [s] of a time plot: frame 0 at the left edge, the last at the right."""
    return uplot.Scale(time=False, auto=False, range=(0.0, max(1, frame_count - 1) / fps))


def read_scrub(value: str, frame_count: int) -> int:
    """The frame under the pointer in the script's message (``x`` a fraction of the width).

    Raises:
        InvalidData: not the script's message, or ``x`` not a finite number.
    """
    if len(value) > _MAX_SCRUB_CHARS:
        raise InvalidData(f"a plot scrub of {len(value)} characters is too long")
    try:
        x = float(json.loads(value)["x"])
    except (ValueError, KeyError, TypeError):
        raise InvalidData(f"not a plot scrub: {value[:80]!r}") from None
    if not np.isfinite(x):
        raise InvalidData(f"a plot scrub's x must be finite, not {x!r}")
    last = max(1, frame_count - 1)
    return int(np.clip(round(x * last), 0, frame_count - 1))


def send_scrub_script(server: viser.ViserServer, titles: Sequence[str], uuid: str) -> None:
    """Send every client (now and later) the script that scrubs from the charts ``titles``."""
    source = (_SCRIPT.replace("__TITLES__", json.dumps(list(titles)))
              .replace("__UUID__", json.dumps(uuid)).replace("__EVERY__", str(_SEND_MS)))
    server.scene._websock_interface.queue_message(  # how viser runs a script on clients
        _messages.RunJavascriptMessage(source=source))
