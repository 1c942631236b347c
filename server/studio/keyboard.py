"""Keys that do one thing: the arrow keys step the frame and leave viser's camera alone.

viser's camera moves with W/A/S/D/Q/E and turns with the arrow keys; its client listens for
them on ``document``. The studio's hotkeys (viser commands, Mantine's ``useHotkeys``) listen on
``document.documentElement``, which a key event reaches first on its way up. A listener on
``documentElement`` that stops the arrow keys' propagation there lets the hotkeys fire and
keeps the keys from the camera; keys typed into a form field (a number box) are left alone, as
both viser and Mantine leave them. W/A/S/D/Q/E still move the camera, the mouse still orbits.

viser has no option for this; it runs arbitrary JavaScript on its clients for Plotly (its
``RunJavascriptMessage``, kept for clients that connect later), and the same message carries
this listener. The page's flag makes a reconnecting client add it once.
"""

from __future__ import annotations

import json

import viser
from viser import _messages

__all__ = ["ARROW_KEYS_JS", "keep_arrow_keys_off_the_camera", "CAMERA_KEYS_TAKEN"]

CAMERA_KEYS_TAKEN = ("ArrowLeft", "ArrowRight", "ArrowUp", "ArrowDown")
"""The keys (``KeyboardEvent.code``) kept from viser's camera controls."""

ARROW_KEYS_JS = """
if (!window.__apprenticeArrowKeys) {
  window.__apprenticeArrowKeys = true;
  const taken = new Set(KEYS);
  document.documentElement.addEventListener("keydown", (event) => {
    const el = event.target;
    const typing = el && (["INPUT", "TEXTAREA", "SELECT"].includes(el.tagName) ||
                          el.isContentEditable);
    if (taken.has(event.code) && !typing) event.stopPropagation();
  });
}
""".replace("KEYS", json.dumps(CAMERA_KEYS_TAKEN))


def keep_arrow_keys_off_the_camera(server: viser.ViserServer) -> None:
    """Send every client (now and later) the listener that keeps the arrow keys for hotkeys."""
    server.scene._websock_interface.queue_message(  # how viser runs a script on clients
        _messages.RunJavascriptMessage(source=ARROW_KEYS_JS))
