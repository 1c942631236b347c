"""Shared fixtures: free ports, settings in a temporary data folder."""

from __future__ import annotations

import os
import socket
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("OMP_NUM_THREADS", "1")

REPO = Path(__file__).resolve().parent.parent


def free_port() -> int:
    """A TCP port on 127.0.0.1 that is free right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def settings(tmp_path: Path):
    """Settings on free ports with the data folder under the test's tmp dir."""
    from server.config import Settings

    return Settings(port=free_port(), studio_port=free_port(), data_dir=tmp_path / "data",
                    recordings_dir=tmp_path / "recordings")
