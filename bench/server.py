"""Load on the REST API: 50 concurrent clients for 10 s, plus the SSE event rate of a run.

Starts a real ``apprentice serve`` on loopback ports (its own data folder, the embedded
recordings if present), then drives it with httpx's async client from this process.

Usage: python bench/server.py [--quick] [--clients 50] [--seconds 10]
Last line: {"bench": "server", "p50_ms", "p99_ms", "rps", "errors", "sse_events_per_s"}.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import httpx  # noqa: E402
import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parent.parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start_server(data: Path) -> tuple[subprocess.Popen, str]:
    port = _free_port()
    exe = Path(sys.executable).with_name("apprentice")
    proc = subprocess.Popen(
        [str(exe), "serve", "--port", str(port), "--studio-port", str(_free_port()),
         "--data", str(data), "--no-build-data"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        env={**os.environ, "MUJOCO_GL": "egl"})
    base = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"{base}/api/health", timeout=1).status_code == 200:
                return proc, base
        except httpx.HTTPError:
            time.sleep(0.2)
    proc.kill()
    raise SystemExit("the server did not start")


async def _client(base: str, paths: list[str], until: float, lat: list[float],
                  errors: list[str], k: int) -> None:
    async with httpx.AsyncClient(base_url=base, timeout=10) as client:
        i = k
        while time.perf_counter() < until:
            path = paths[i % len(paths)]
            i += 1
            t0 = time.perf_counter()
            try:
                r = await client.get(path)
                if r.status_code != 200:
                    errors.append(f"{path}: {r.status_code}")
            except httpx.HTTPError as exc:
                errors.append(f"{path}: {type(exc).__name__}")
                continue
            lat.append(time.perf_counter() - t0)


async def _load(base: str, paths: list[str], clients: int, seconds: float):
    lat: list[float] = []
    errors: list[str] = []
    until = time.perf_counter() + seconds
    await asyncio.gather(*(_client(base, paths, until, lat, errors, k) for k in range(clients)))
    return np.asarray(lat), errors


def _sse_rate(base: str, run_id: str, seconds: float) -> float:
    count, t0 = 0, time.perf_counter()
    with httpx.stream("GET", f"{base}/api/runs/{run_id}/events", timeout=30) as r:
        for line in r.iter_lines():
            if line.startswith("event: progress"):
                count += 1
            if line.startswith("event: end") or time.perf_counter() - t0 > seconds:
                break
    return count / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--seconds", type=float, default=10.0)
    args = ap.parse_args()
    seconds = 3.0 if args.quick else args.seconds
    with tempfile.TemporaryDirectory() as tmp:
        proc, base = _start_server(Path(tmp) / "data")
        try:
            run = httpx.post(f"{base}/api/runs", json={
                "experiment": "via-point",
                "config": {"series": 4, "iterations": 200, "rollouts_per_iteration": 10}}).json()
            paths = ["/api/recordings", f"/api/runs/{run['id']}"]
            lat, errors = asyncio.run(_load(base, paths, args.clients, seconds))
            sse = _sse_rate(base, run["id"], seconds)
            httpx.delete(f"{base}/api/runs/{run['id']}")
            n_rec = httpx.get(f"{base}/api/recordings").json()["total"]
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=30)
    p50, p99 = (float(np.percentile(lat, q) * 1000) for q in (50, 99))
    rps = len(lat) / seconds
    print(f"{'clients':>10} {'seconds':>8} {'requests':>9} {'p50 ms':>8} {'p99 ms':>8} "
          f"{'rps':>8} {'errors':>7} {'sse/s':>7} {'recordings':>10}")
    print(f"{args.clients:>10} {seconds:>8.1f} {len(lat):>9} {p50:>8.2f} {p99:>8.2f} "
          f"{rps:>8.1f} {len(errors):>7} {sse:>7.1f} {n_rec:>10}")
    if errors:
        print("first errors:", errors[:5])
    print(json.dumps({"bench": "server", "p50_ms": round(p50, 3), "p99_ms": round(p99, 3),
                      "rps": round(rps, 1), "errors": len(errors),
                      "sse_events_per_s": round(sse, 2), "clients": args.clients,
                      "seconds": seconds, "recordings": n_rec}))


if __name__ == "__main__":
    main()
