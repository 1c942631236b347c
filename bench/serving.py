"""What the server benchmarks share: a free loopback port, and waiting for a started server."""

from __future__ import annotations

import socket
import subprocess
import time
from pathlib import Path

import httpx

__all__ = ["free_port", "wait_healthy"]


def free_port() -> int:
    """A TCP port free on 127.0.0.1 right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_healthy(proc: subprocess.Popen, base: str, log_path: Path | None = None,
                 timeout_s: float = 120.0) -> None:
    """Return once ``GET {base}/api/health`` answers 200; exit if the server dies or is late."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            log = log_path.read_text() if log_path is not None else ""
            raise SystemExit(f"the server exited with {proc.returncode}: {log}")
        try:
            if httpx.get(f"{base}/api/health", timeout=1).status_code == 200:
                return
        except httpx.HTTPError:
            time.sleep(0.2)
    proc.kill()
    raise SystemExit("the server did not start")
