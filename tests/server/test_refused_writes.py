"""Writes the OS refuses (a full disk, a quota): a clear 4xx, nothing left behind, store intact.

A real ``apprentice serve`` runs under a per-file size limit (``RLIMIT_FSIZE``, with SIGXFSZ
ignored so that ``write`` fails with EFBIG as it fails with ENOSPC on a full disk): any file the
server writes past 2 MB is refused, wherever it lies.
"""

from __future__ import annotations

import io
import os
import resource
import signal
import subprocess
import zipfile
from pathlib import Path

import httpx
import numpy as np

from tests.server.serving import serve_command, wait_for_health

LIMIT = 2 << 20  # [bytes]


def _limit_file_size() -> None:
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (LIMIT, LIMIT))


def _trajectory(n: int) -> bytes:
    buf = io.BytesIO()
    np.savez(buf, t=np.arange(n) / 100.0, position=np.zeros((n, 3)))
    return buf.getvalue()


def _zipped(member: bytes) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("trajectory.npz", member)
    return buf.getvalue()


def _files(root: Path) -> set[str]:
    return {str(p.relative_to(root)) for p in root.rglob("*") if p.is_file()}


def test_refused_writes_are_4xx_and_leave_the_store_as_it_was(tmp_path: Path) -> None:
    data, spool = tmp_path / "data", tmp_path / "spool"
    spool.mkdir()
    cmd, port = serve_command(data, tmp_path / "rec")
    env = {**os.environ, "APPRENTICE_STUDIO": "0", "TMPDIR": str(spool)}
    proc = subprocess.Popen(cmd, preexec_fn=_limit_file_size, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    base = f"http://127.0.0.1:{port}"
    form = {"task": "milk", "fps": "100"}
    try:
        wait_for_health(base, proc)
        small = httpx.post(f"{base}/api/recordings", data=form,
                           files={"files": ("r.zip", _zipped(_trajectory(100)))}, timeout=60)
        assert small.status_code == 201, small.text
        before = _files(data)
        big = _trajectory(200_000)
        assert len(big) > LIMIT
        # Unpacking a small zip whose member is over the limit: our own write is refused.
        r = httpx.post(f"{base}/api/recordings", data=form,
                       files={"files": ("r.zip", _zipped(big))}, timeout=60)
        assert 400 <= r.status_code < 500 and "File too large" in r.json()["detail"], r.text
        # A loose file over the limit: the multipart spool's write is refused.
        r = httpx.post(f"{base}/api/recordings", data=form,
                       files={"files": ("trajectory.npz", big)}, timeout=60)
        assert 400 <= r.status_code < 500, r.text
        assert _files(data) - before <= {"apprentice.sqlite3-wal", "apprentice.sqlite3-shm"}
        assert list(spool.iterdir()) == []
        listing = httpx.get(f"{base}/api/recordings").json()
        assert [item["id"] for item in listing["items"]] == [small.json()["id"]]
        again = httpx.post(f"{base}/api/recordings", data=form,
                           files={"files": ("r.zip", _zipped(_trajectory(50)))}, timeout=60)
        assert again.status_code == 201 and httpx.get(f"{base}/api/health").status_code == 200
    finally:
        proc.kill()
        proc.wait()
