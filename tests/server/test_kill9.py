"""kill -9 of a real server during a run and during an upload: nothing partial survives."""

from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from pathlib import Path

import httpx

from tests.server.serving import serve_command, wait_for_health


def _serve(tmp_path: Path, data: Path) -> tuple[subprocess.Popen, str]:
    cmd, port = serve_command(data, tmp_path / "rec")
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    wait_for_health(base, proc)
    return proc, base


def _workers_of(pid: int) -> list[int]:
    out = subprocess.run(["ps", "-o", "pid=", "--ppid", str(pid)], capture_output=True,
                         text=True).stdout
    return [int(x) for x in out.split()]


def _gone(pid: int, timeout: float = 10.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
            stat = Path(f"/proc/{pid}/stat").read_text().split()[2]
            if stat == "Z":
                return True
        except (ProcessLookupError, FileNotFoundError):
            return True
        time.sleep(0.2)
    return False


def test_kill9_during_a_run_marks_it_interrupted_and_it_can_run_again(tmp_path: Path) -> None:
    data = tmp_path / "data"
    proc, base = _serve(tmp_path, data)
    config = {"series": 2, "learner": {"iterations": 400}}
    run = httpx.post(f"{base}/api/runs", json={"experiment": "via-point", "config": config}
                     ).json()
    deadline = time.monotonic() + 60
    while httpx.get(f"{base}/api/runs/{run['id']}").json()["events"] < 2:
        assert time.monotonic() < deadline
        time.sleep(0.2)
    workers = _workers_of(proc.pid)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert workers and all(_gone(w) for w in workers), "a worker outlived the server"
    proc, base = _serve(tmp_path, data)
    try:
        after = httpx.get(f"{base}/api/runs/{run['id']}").json()
        assert after["status"] == "interrupted" and after["events"] >= 2
        again = httpx.post(f"{base}/api/runs", json={"experiment": "via-point", "config": {
            "series": 1,
            "learner": {"iterations": 2, "rollouts_per_iteration": 4, "n_best": 4}}}).json()
        deadline = time.monotonic() + 60
        while httpx.get(f"{base}/api/runs/{again['id']}").json()["status"] != "done":
            assert time.monotonic() < deadline
            time.sleep(0.2)
    finally:
        proc.kill()
        proc.wait()


def test_kill9_during_an_upload_leaves_no_partial_recording(tmp_path: Path) -> None:
    data = tmp_path / "data"
    proc, base = _serve(tmp_path, data)

    def slow_body():
        yield b"--b\r\nContent-Disposition: form-data; name=\"files\"; filename=\"v.mp4\"\r\n\r\n"
        for _ in range(200):
            yield b"\0" * 65536
            time.sleep(0.01)

    def upload() -> None:
        try:
            httpx.post(f"{base}/api/recordings", content=slow_body(), timeout=30,
                       headers={"content-type": "multipart/form-data; boundary=b"})
        except httpx.HTTPError:
            pass

    t = threading.Thread(target=upload)
    t.start()
    time.sleep(1.0)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    t.join()
    proc, base = _serve(tmp_path, data)
    try:
        assert httpx.get(f"{base}/api/recordings").json()["total"] == 0
        leftovers = [p for p in data.rglob("*") if p.is_file()
                     and not p.name.startswith("apprentice.sqlite3")]
        assert leftovers == []
    finally:
        proc.kill()
        proc.wait()
