"""`apprentice serve` as a real process: it answers, then SIGTERM stops it cleanly."""

from __future__ import annotations

import os
import signal
import subprocess
from pathlib import Path

from tests.server.serving import serve_command, wait_for_health


def _children(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True, text=True)
    return [int(x) for x in out.stdout.split()]


def test_serve_answers_and_stops_on_sigterm(tmp_path: Path) -> None:
    cmd, port = serve_command(tmp_path / "data", tmp_path / "rec")
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        body = wait_for_health(f"http://127.0.0.1:{port}", proc)
        assert body["status"] == "ok"
        assert body["studio_url"].startswith("http://127.0.0.1:")
        assert (tmp_path / "data" / "apprentice.sqlite3").exists()
        kids = _children(proc.pid)
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
        log = proc.stdout.read().decode() if proc.stdout else ""
        proc.stdout.close()
    assert code == 0, log
    assert "Application shutdown complete" in log
    for kid in kids:  # no stray process left behind
        assert not Path(f"/proc/{kid}").exists() or _is_zombie(kid)


def _is_zombie(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] == "Z"
    except OSError:
        return True
