"""The Library's player hides the RGB | depth image for a recording without frames."""

from __future__ import annotations

import numpy as np
import viser

from core.io import Recording
from server.studio.playback import Playback


def _recording(rec_id: str, rgb: np.ndarray | None) -> Recording:
    t = np.linspace(0.0, 1.0, 31)
    return Recording(id=rec_id, task="wave", source="uploaded", fps=30.0, frame_count=31, t=t,
                     position=np.stack([t, 0 * t, 0 * t], axis=1), rgb=rgb)


def test_the_image_is_hidden_without_video_and_shown_with_it():
    server = viser.ViserServer(port=0, verbose=False)
    try:
        playback = Playback(server)
        playback.load(_recording("path-only", None))
        assert playback.image.visible is False
        frames = np.zeros((31, 24, 32, 3), np.uint8)
        frames[:, :, :, 0] = np.arange(31, dtype=np.uint8)[:, None, None] * 8
        playback.load(_recording("with-video", frames))
        assert playback.image.visible is True
        playback.seek(5)
        assert playback.image.image[0, 0, 0] == frames[5, 0, 0, 0]
    finally:
        server.stop()
