"""Request time limits on a real ``apprentice serve``: slow requests get 503, streams do not."""

from __future__ import annotations

import io
import json
import os
import select
import socket
import subprocess
import time
import zipfile
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from core.io import save_recording
from tests.server.conftest import files_on_disk, make_recording
from tests.server.serving import serve_command, wait_for_health

REQUEST_LIMIT_S = 0.5
UPLOAD_LIMIT_S = 4.0


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[str, Path]]:
    root = tmp_path_factory.mktemp("limits")
    save_recording(root / "rec", make_recording("milk-00", "milk"))
    cmd, port = serve_command(root / "data", root / "rec")
    env = {**os.environ, "APPRENTICE_REQUEST_TIMEOUT_S": str(REQUEST_LIMIT_S),
           "APPRENTICE_UPLOAD_TIMEOUT_S": str(UPLOAD_LIMIT_S)}
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    base = f"http://127.0.0.1:{port}"
    try:
        wait_for_health(base, proc)
        yield base, root / "data"
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def _trickle(base: str, head: str, parts: list[bytes], pause_s: float) -> tuple[int, dict, float]:
    """Send a request's head, then its body in parts with pauses; (status, JSON, seconds)."""
    host, port = base.removeprefix("http://").split(":")
    t0 = time.monotonic()
    with socket.create_connection((host, int(port)), timeout=30) as sock:
        sock.sendall(head.encode())
        try:
            for part in parts:
                sock.sendall(part)
                if select.select([sock], [], [], pause_s)[0]:
                    break  # the server answered before the whole body came
        except OSError:
            pass  # the server answered and closed while the body was still coming
        data = b""
        while chunk := sock.recv(65536):
            data += chunk
    status = int(data.split(b" ", 2)[1])
    body = data.split(b"\r\n\r\n", 1)[1]
    return status, json.loads(body) if body else {}, time.monotonic() - t0


def _head(method: str, path: str, content_type: str, length: int) -> str:
    return (f"{method} {path} HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: {content_type}\r\n"
            f"Content-Length: {length}\r\nConnection: close\r\n\r\n")


def _upload_body(boundary: str, folder: Path) -> bytes:
    buf = io.BytesIO()
    save_recording(folder, make_recording("slow-00", "milk", seed=3, video=False))
    with zipfile.ZipFile(buf, "w") as zf:
        for p in (folder / "slow-00").iterdir():
            zf.write(p, f"slow-00/{p.name}")
    return (f"--{boundary}\r\nContent-Disposition: form-data; name=\"files\"; "
            f"filename=\"slow-00.zip\"\r\nContent-Type: application/zip\r\n\r\n").encode() + \
        buf.getvalue() + f"\r\n--{boundary}--\r\n".encode()


def test_a_request_whose_body_trickles_past_the_limit_gets_503(server) -> None:
    base, _ = server
    body = json.dumps({"segments": [{"action": "pour", "start": 0, "end": 10}]}).encode()
    head = _head("PUT", "/api/recordings/milk-00/labels", "application/json", len(body))
    status, answer, seconds = _trickle(base, head, [body[:5], body[5:10], body[10:]], 0.6)
    assert status == 503
    assert "request_timeout_s" in answer["detail"] and "0.5 s" in answer["detail"]
    assert seconds < REQUEST_LIMIT_S + 2.5  # answered at the limit, not after the body
    labels = httpx.get(f"{base}/api/recordings/milk-00/labels").json()["segments"]
    assert {"action": "pour", "start": 0, "end": 10} not in labels


def test_a_request_in_time_is_answered(server) -> None:
    base, _ = server
    body = json.dumps({"segments": [{"action": "pour", "start": 0, "end": 10}]}).encode()
    head = _head("PUT", "/api/recordings/milk-00/labels", "application/json", len(body))
    status, answer, _ = _trickle(base, head, [body], 0.0)
    assert status == 200 and answer["segments"] == [{"action": "pour", "start": 0, "end": 10}]


def test_an_upload_has_its_own_longer_limit(server, tmp_path: Path) -> None:
    base, _ = server
    boundary = "apprentice-limit-test"
    body = _upload_body(boundary, tmp_path)
    head = _head("POST", "/api/recordings", f"multipart/form-data; boundary={boundary}",
                 len(body))
    third = len(body) // 3
    parts = [body[:third], body[third:2 * third], body[2 * third:]]
    status, answer, seconds = _trickle(base, head, parts, 0.4)  # longer than 0.5 s in all
    assert status == 201, answer
    assert answer["task"] == "milk" and seconds > REQUEST_LIMIT_S
    assert httpx.delete(f"{base}/api/recordings/{answer['id']}").status_code == 204


def test_an_upload_that_stalls_past_its_limit_gets_503_and_leaves_nothing(
        server, tmp_path: Path) -> None:
    base, data = server
    boundary = "apprentice-limit-test"
    body = _upload_body(boundary, tmp_path)
    head = _head("POST", "/api/recordings", f"multipart/form-data; boundary={boundary}",
                 len(body))
    before = files_on_disk(data / "uploads") if (data / "uploads").exists() else set()
    half = len(body) // 2
    status, answer, seconds = _trickle(base, head, [body[:half], body[half:]], UPLOAD_LIMIT_S + 3)
    assert status == 503 and "upload_timeout_s" in answer["detail"]
    assert UPLOAD_LIMIT_S <= seconds < UPLOAD_LIMIT_S + 2.5
    listing = httpx.get(f"{base}/api/recordings").json()
    assert [r["id"] for r in listing["items"]] == ["milk-00"]
    after = files_on_disk(data / "uploads") if (data / "uploads").exists() else set()
    assert after == before
    staging = data / "staging"
    assert not staging.exists() or not files_on_disk(staging)


def test_an_event_stream_outlives_the_request_limit(server) -> None:
    base, _ = server
    run = httpx.post(f"{base}/api/runs", json={
        "experiment": "via-point",
        "config": {"series": 1, "learner": {"iterations": 2000, "rollouts_per_iteration": 4}}}
    ).json()
    t0, last, lines = time.monotonic(), 0.0, 0
    try:
        with httpx.stream("GET", f"{base}/api/runs/{run['id']}/events", timeout=30) as r:
            assert r.status_code == 200
            for line in r.iter_lines():
                lines += 1
                last = time.monotonic() - t0
                if last > 4 * REQUEST_LIMIT_S or line.startswith("event: end"):
                    break
    finally:
        httpx.delete(f"{base}/api/runs/{run['id']}")
    assert last > 4 * REQUEST_LIMIT_S and lines > 0
