"""core.io.depth_frames: a depth frame by index equals the archive as numpy loads it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from core.errors import NotFound
from core.io import DepthReader, load_recording, save_recording
from tests.io.test_video import T, _rec


@pytest.mark.parametrize("video_format", ["mp4", "npz"])
def test_depth_frames_in_any_order_equal_the_stored_archive(tmp_path: Path,
                                                            video_format: str) -> None:
    back = load_recording(save_recording(tmp_path, _rec(), video_format=video_format))
    if video_format == "npz":
        with np.load(back.path / "rgbd.npz") as z:
            full = z["depth"]
    else:
        with np.load(back.path / "depth.npz") as z:
            full = z["depth_mm"].astype(np.float32) * np.float32(1e-3)
    reader = DepthReader(back)
    try:
        for k in (4, 5, 6, 2, 3, T - 1, 0):  # on, back, on, a jump
            np.testing.assert_array_equal(reader.frame(k), full[k], err_msg=f"frame {k}")
        with pytest.raises(NotFound, match=f"frame {T} does not exist"):
            reader.frame(T)
    finally:
        reader.close()


def test_a_recording_without_depth_says_so(tmp_path: Path) -> None:
    rec = _rec()
    back = load_recording(save_recording(tmp_path, type(rec)(**{**rec.__dict__, "depth": None})))
    with pytest.raises(NotFound, match="has no depth"):
        DepthReader(back).frame(0)
