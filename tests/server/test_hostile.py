"""Hostile input against a real ``apprentice serve``: a 4xx naming the problem, nothing kept,
the server's memory bounded (measured from outside), loopback not an open door.

One server process for the module, with a 64 MiB input budget; its RSS is read from /proc.
"""

from __future__ import annotations

import io
import json
import os
import socket
import subprocess
import time
import zipfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import cv2
import httpx
import numpy as np
import pytest
import viser

from core.io import CameraIntrinsics, save_recording
from tests.server.conftest import files_on_disk, make_recording
from tests.server.memory import rss_growth
from tests.server.serving import serve_command, wait_for_health

BUDGET = 64 * 2**20  # APPRENTICE_MAX_INPUT_BYTES of the server under test
MB = 2**20


@dataclass(frozen=True)
class Server:
    base: str
    data: Path
    pid: int
    log: Path

    @property
    def netloc(self) -> str:
        return self.base.removeprefix("http://")


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Server]:
    root = tmp_path_factory.mktemp("hostile")
    recordings = root / "rec"
    save_recording(recordings, make_recording("milk-00", "milk", frames=90))
    save_recording(recordings, make_recording("long-00", "milk", frames=20_000, video=False))
    rec = make_recording("rgbd-00", "milk", frames=40)
    depth = np.full((40, 48, 64), 1.5, np.float32)
    cam = CameraIntrinsics.from_fovy(64, 48, 43.0)
    save_recording(recordings, type(rec)(**{**rec.__dict__, "depth": depth, "camera": cam}),
                   video_format="npz")
    cmd, port = serve_command(root / "data", recordings)
    log = root / "server.log"
    env = {**os.environ, "APPRENTICE_MAX_INPUT_BYTES": str(BUDGET)}
    with open(log, "w") as out:
        proc = subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=env)
    base = f"http://127.0.0.1:{port}"
    try:
        wait_for_health(base, proc)
        yield Server(base, root / "data", proc.pid, log)
    finally:
        proc.terminate()
        proc.wait(timeout=30)


def _stored(server: Server) -> tuple[set[str], int]:
    uploads, staging = server.data / "uploads", server.data / "staging"
    files = (files_on_disk(uploads) if uploads.exists() else set()) | (
        files_on_disk(staging) if staging.exists() else set())
    return files, httpx.get(f"{server.base}/api/recordings").json()["total"]


def _faults(server: Server, send, status: int, *words: str,
            budget: int | None = None) -> list[str]:
    """Send a hostile input; the faults of its refusal (empty: refused as it should be).

    Checks the status, that the message names every one of ``words``, that nothing stayed
    (no file, no row) and, given ``budget``, the server's RSS growth while it answered.
    """
    before = _stored(server)
    with rss_growth(server.pid) as growth:
        r = send()
    if r.status_code != status:
        return [f"status {r.status_code}, expected {status}: {r.text[:300]}"]
    text = json.dumps(r.json()["detail"])
    problems = [f"the message does not name {w!r}: {text}" for w in words if w not in text]
    if _stored(server) != before:
        problems.append("a file or a row stayed behind")
    if budget is not None and growth.peak >= budget:
        problems.append(f"RSS grew {growth.peak / MB:.0f} MB, budget {budget / MB:.0f} MB")
    return problems


def _upload(server: Server, name: str, data: bytes, **form: str) -> httpx.Response:
    return httpx.post(f"{server.base}/api/recordings", files=[("files", (name, data))],
                      data={"task": "milk", **form}, timeout=60)


def _npy_header(shape: tuple[int, ...], descr: str) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False,
                                               "shape": shape})
    return buf.getvalue()


def _deflated(name: str, head: bytes, block: bytes, n_bytes: int) -> bytes:
    """A zip of one member: ``head``, then ``block`` repeated to ``n_bytes``, deflated."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as zf, \
            zf.open(name, "w", force_zip64=True) as member:
        member.write(head)
        for _ in range(n_bytes // len(block)):
            member.write(block)
    return buf.getvalue()


# -- sizes before the work ------------------------------------------------------------------------


def test_an_npz_bomb_is_refused_before_it_is_inflated(server: Server) -> None:
    bomb = _deflated("t.npy", _npy_header((2**26,), "<f8"), b"\0" * MB, 2**29)  # 512 MiB
    assert len(bomb) < 4 * MB
    assert not _faults(server, lambda: _upload(server, "bomb.npz", bomb), 422, "bomb.npz",
             "exceeds", str(BUDGET), budget=16 * MB)


def test_a_header_claiming_more_than_its_member_holds_is_refused(server: Server) -> None:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("t.npy", _npy_header((10**9,), "<f8") + b"\0" * 80)  # claims 8 GB
    assert not _faults(server, lambda: _upload(server, "lie.npz", buf.getvalue()), 422, "lie.npz",
             "(1000000000,)", "holds", budget=16 * MB)


def test_a_csv_bomb_stops_at_the_row_cap(server: Server) -> None:
    bomb = _deflated("hand.csv", b"t,x,y\n", b"0,0,0\n" * 10_000, 1_200_000 * 6)
    assert not _faults(server, lambda: httpx.post(f"{server.base}/api/recordings", files=[
        ("files", ("csv.zip", bomb))], data={"task": "milk"}, timeout=60), 422, "hand.csv",
        "more than 1000000 rows", budget=BUDGET)


def test_a_video_frame_bomb_is_scanned_one_frame_at_a_time(server: Server,
                                                          tmp_path: Path) -> None:
    path = tmp_path / "bomb.mp4"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"mp4v"), 30.0, (1920, 1080))
    frame = np.zeros((1080, 1920, 3), np.uint8)
    for k in range(120):  # 750 MB decoded, about 100 kB encoded
        frame[:8, :8] = k
        writer.write(frame)
    writer.release()
    with rss_growth(server.pid) as growth:
        r = _upload(server, "clip.mp4", path.read_bytes())
    assert r.status_code == 201, r.text
    assert r.json()["frames"] == 120
    assert growth.peak < 128 * MB, f"RSS grew {growth.peak / MB:.0f} MB for a 750 MB video"
    assert httpx.delete(f"{server.base}/api/recordings/{r.json()['id']}").status_code == 204


def test_json_bodies_are_sized_before_they_are_parsed(server: Server) -> None:
    runs = f"{server.base}/api/runs"
    count = len(httpx.get(runs).json())
    big = b'{"experiment": "via-point", "config": {"x": "' + b"a" * 50 * MB + b'"}}'
    assert not _faults(server, lambda: httpx.post(runs, content=big, headers={
        "content-type": "application/json"}, timeout=60), 413, "max_body_bytes", budget=16 * MB)
    deep = b'{"experiment": "via-point", "config": ' + b"[" * 100_000 + b"]" * 100_000 + b"}"
    assert not _faults(server, lambda: httpx.post(runs, content=deep), 422, "nested 100001 levels",
             "max_json_depth")
    digits = b'{"experiment": "via-point", "config": {"seed": ' + b"9" * 5000 + b"}}"
    assert not _faults(server, lambda: httpx.post(runs, content=digits), 422, "5000 digits")
    assert len(httpx.get(runs).json()) == count  # no run was made


@pytest.mark.parametrize(("name", "arrays", "words"), [
    ("nan_t.npz", {"t": np.array([0.0, np.nan, np.nan]), "position": np.zeros((3, 3))},
     ("'t' ends at nan", "finite")),
    ("zero_d.npz", {"events": np.uint8(1)}, ("zero_d.npz['events']", "1 dimensions", "()")),
    ("zero_d_t.npz", {"t": np.float64(2.0), "position": np.zeros((2, 3))},
     ("zero_d_t.npz['t']", "()")),
    ("depth2.npz", {"depth": np.ones((4, 4), np.float32)},
     ("depth2.npz['depth']", "3 dimensions")),
])
def test_arrays_that_gave_500_name_the_problem(server: Server, name: str, arrays: dict,
                                               words: tuple[str, ...]) -> None:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    assert not _faults(server, lambda: _upload(server, name, buf.getvalue()), 422, *words)


def test_a_300_character_file_name_is_refused(server: Server) -> None:
    buf = io.BytesIO()
    np.savez(buf, events=np.zeros(10, np.uint8))
    assert not _faults(server, lambda: _upload(server, "a" * 296 + ".npz", buf.getvalue()), 422,
             "300 characters", "200 bytes")


@pytest.mark.parametrize(("path", "headers", "status", "words"), [
    ("/studio/%00", {}, 404, ("no studio file",)),
    ("/studio/%2e%2e/%2e%2e/etc/passwd", {}, 404, ("no studio file",)),
    ("/api/runs/x/events", {"Last-Event-ID": str(2**63)}, 422, ("less than or equal",)),
    ("/api/runs/x/events", {"Last-Event-ID": "9" * 5000}, 422, ("Last-Event-ID",)),
    ("/api/recordings/milk-00/frames/" + str(2**70), {}, 404, ("does not exist",)),
])
def test_reads_that_gave_500_name_the_problem(server: Server, path: str, headers: dict,
                                              status: int, words: tuple[str, ...]) -> None:
    assert not _faults(server, lambda: httpx.get(server.base + path, headers=headers), status,
                       *words)


# -- bounded algorithms ---------------------------------------------------------------------------


def _psm(server: Server) -> str:
    r = httpx.post(f"{server.base}/api/models", json={
        "kind": "psm", "action": "pour", "recordings": ["milk-00"]}, timeout=60)
    assert r.status_code == 201, r.text
    return r.json()["id"]


def test_recognition_of_a_long_recording_is_bounded(server: Server) -> None:
    url = f"{server.base}/api/models/{_psm(server)}/recognize"
    with rss_growth(server.pid) as growth:
        r = httpx.post(url, json={"recording": "long-00", "top": 3}, timeout=60)
    assert r.status_code == 200, r.text
    segments = r.json()["segments"]
    assert len(segments) == 3
    longest = max(s["end"] - s["start"] for s in segments)
    assert longest <= int(np.ceil(30 * 1.25))  # the training segment had 30 frames
    assert growth.peak < 64 * MB, f"RSS grew {growth.peak / MB:.0f} MB on T = 20000"
    assert not _faults(server, lambda: httpx.post(url, json={
        "recording": "long-00", "max_length": 20_000}), 422, "windows", "max_length")


def test_n_basis_is_checked_before_anything_is_allocated(server: Server) -> None:
    url = f"{server.base}/api/models"
    before = _rss(server)
    for n in (20_000_000, 10**9):
        assert not _faults(server, lambda n=n: httpx.post(url, json={
            "kind": "dmp", "action": "pour", "recordings": ["milk-00"],
            "params": {"n_basis": n}}), 422, "n_basis", budget=16 * MB)
    assert not _faults(server, lambda: httpx.post(url, json={
        "kind": "aldmp", "action": "pour", "recordings": ["milk-00"],
        "params": {"n_basis": 1000}}), 422, "1000 basis functions need at least 1000 samples")
    assert _rss(server) - before < 16 * MB  # nothing is kept (no cache of a large basis)


def _rss(server: Server) -> int:
    from tests.server.memory import status_bytes

    return status_bytes(server.pid, "VmRSS")


def test_frame_k_of_a_stored_rgbd_recording_costs_one_frame(server: Server) -> None:
    with rss_growth(server.pid) as growth:
        r = httpx.get(f"{server.base}/api/recordings/rgbd-00/frames/39")
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    assert growth.peak < 16 * MB


# -- loopback is not an open door -----------------------------------------------------------------


def test_a_foreign_host_is_refused_on_loopback(server: Server) -> None:
    for method in ("GET", "DELETE"):
        assert not _faults(server, lambda method=method: httpx.request(
            method, f"{server.base}/api/recordings/milk-00",
            headers={"host": "evil.example:8000"}), 400, "evil.example", "DNS rebinding")
    assert httpx.get(f"{server.base}/api/recordings/milk-00").status_code == 200
    ok = httpx.get(f"{server.base}/api/health", headers={"host": f"localhost:{server.base[-5:]}"})
    assert ok.status_code == 200


def test_a_cross_site_write_is_refused_and_a_same_origin_one_is_not(server: Server) -> None:
    events = b"[0, 1, 0, 0, 1, 0, 0, 0, 1, 0]"

    def post(origin: str) -> httpx.Response:
        return httpx.post(f"{server.base}/api/recordings", files=[("files", ("e.json", events))],
                          data={"task": "milk"}, headers={"origin": origin})

    assert not _faults(server, lambda: post("http://evil.example"), 403, "cross-site",
             "http://evil.example")
    assert not _faults(server, lambda: post("null"), 403, "cross-site")
    same = post(server.base)
    assert same.status_code == 201, same.text
    assert httpx.delete(f"{server.base}/api/recordings/{same.json()['id']}",
                        headers={"origin": server.base}).status_code == 204


def _handshake(port: int, headers: dict[str, str]) -> bytes:
    """A websocket handshake to viser's port; what came back first after the 101."""
    lines = ["GET / HTTP/1.1", "Upgrade: websocket", "Connection: Upgrade",
             "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==", "Sec-WebSocket-Version: 13",
             f"Sec-WebSocket-Protocol: viser-v{viser.__version__}",
             *(f"{k}: {v}" for k, v in headers.items())]
    with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
        sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        data = b""
        while b"\r\n\r\n" not in data:
            data += sock.recv(65536)
        head, _, rest = data.partition(b"\r\n\r\n")
        assert b" 101 " in head.split(b"\r\n")[0]
        sock.settimeout(5)
        while len(rest) < 4:
            rest += sock.recv(65536)
    return rest


def test_viser_refuses_a_foreign_host_and_a_cross_site_websocket(server: Server) -> None:
    studio = httpx.get(f"{server.base}/api/health").json()["studio_url"]
    port = int(studio.rsplit(":", 1)[1].rstrip("/"))
    for headers in ({"Host": f"evil.example:{port}"},
                    {"Host": f"127.0.0.1:{port}", "Origin": "http://evil.example"}):
        first = _handshake(port, headers)
        assert first[0] == 0x88, first[:20]  # a close frame: not one byte of the studio
        assert int.from_bytes(first[2:4], "big") == 1008
    served = _handshake(port, {"Host": f"127.0.0.1:{port}", "Origin": f"http://127.0.0.1:{port}"})
    assert served[0] != 0x88  # the studio's own page: its scene messages come


def test_the_token_never_reaches_the_access_log(server: Server) -> None:
    secret = "s3cret-token-value"
    assert httpx.get(f"{server.base}/api/health?token={secret}&x=1").status_code == 200
    time.sleep(0.5)
    log = server.log.read_text()
    assert "/api/health?token=<redacted>&x=1" in log  # the request was logged ...
    assert secret not in log  # ... without the token


def test_server_paths_in_run_configs_stay_in_the_library(server: Server) -> None:
    for folder in ("/etc", "../../..", str(server.data)):
        body = {"experiment": "kitchen", "config": {"recordings_dir": folder}}
        assert not _faults(server, lambda body=body: httpx.post(f"{server.base}/api/runs",
                                                                json=body),
                           422, "recordings_dir", "outside the library")


def test_a_server_path_inside_the_library_is_kept_resolved(tmp_path: Path) -> None:
    """A folder inside the library passes, written absolute (the worker reads what was
    checked, whatever its working directory); a symlink out of the library is refused."""
    from types import SimpleNamespace

    from core.errors import InvalidParameter
    from server.services.runs import check_server_paths

    embedded, uploads = tmp_path / "recordings", tmp_path / "data" / "uploads"
    (embedded / "set").mkdir(parents=True)
    uploads.mkdir(parents=True)
    (uploads / "out").symlink_to("/etc")
    ctx = SimpleNamespace(library=SimpleNamespace(embedded=embedded, uploads=uploads))
    twisted = str(uploads / ".." / ".." / "recordings" / "set")
    kept = check_server_paths(ctx, {"seed": 1, "a": {"recordings_dir": twisted}})
    assert kept == {"seed": 1, "a": {"recordings_dir": str((embedded / "set").resolve())}}
    with pytest.raises(InvalidParameter, match="a.recordings_dir.*outside the library"):
        check_server_paths(ctx, {"a": {"recordings_dir": str(uploads / "out")}})


def test_motion_files_are_sized_against_the_budget_and_never_a_500(server: Server) -> None:
    """A text motion file may be the budget over MOTION_TEXT_COST; a DeepMimic number of
    thousands of digits is a 422 naming it (json raised ValueError: a 500)."""
    from server.uploads import MOTION_TEXT_COST

    most = BUDGET // MOTION_TEXT_COST
    bvh = b"HIERARCHY\nROOT Hips\n{\n" + b" " * most + b"}\nMOTION\nFrames: 2\n"
    assert not _faults(server, lambda: _upload(server, "m.bvh", bvh, task="other", unit="cm"), 422,
             "m.bvh", "exceeds the limit of", str(most))
    long_number = b'{"Loop": "none", "Frames": [[' + b"9" * 5000 + b"]]}"
    assert not _faults(server, lambda: _upload(server, "m.txt", long_number, task="other"), 422,
             "m.txt", "a number too long")
