"""A real ``apprentice serve`` process for the tests that need one."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import httpx

from tests.conftest import free_port


def serve_command(data: Path, recordings: Path) -> tuple[list[str], int]:
    """The command line of a server on free loopback ports, and its API port."""
    port = free_port()
    exe = Path(sys.executable).with_name("apprentice")
    return [str(exe), "serve", "--port", str(port), "--studio-port", str(free_port()),
            "--data", str(data), "--recordings", str(recordings), "--no-build-data"], port


def wait_for_health(base: str, proc: subprocess.Popen, timeout: float = 60.0) -> dict:
    """Poll ``/api/health`` until it answers 200; fail if the process exits first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, "the server exited early"
        try:
            r = httpx.get(f"{base}/api/health", timeout=1.0)
            if r.status_code == 200:
                return r.json()
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    raise AssertionError(f"no answer from {base} within {timeout} s")
