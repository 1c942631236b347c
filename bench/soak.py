"""Soak: uploads, label edits, deletes, reads and learning runs for minutes against a real server.

Starts ``apprentice serve`` on free loopback ports (a temporary data folder, an empty embedded
data set, the studio off, no data build), then drives it over REST with concurrent httpx
clients:
- uploaders: upload a small valid recording (a zip of the folder format, made with
  ``core.io``), read it back, edit its labels (PUT, then GET must return them),
  and delete their oldest recordings beyond a few;
- readers: list recordings and runs, health;
- runners: start a small via-point run, follow its SSE stream to the end, check the run.
Every answer is checked (status code and content); anything else counts as an error. The
server process's resident memory is measured after a warm-up and at the end. At the end every
run started must be done (none lost, none failed).

Usage: python bench/soak.py [--quick] [--seconds 180] [--executor local|ray]
Last line: {"bench": "soak", "requests", "errors", "rss_growth_mb", "runs_done", "runs_failed"}.
Targets: 0 errors, no run lost, RSS growth < 50 MB.
"""

from __future__ import annotations

import argparse
import asyncio
import io
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
import zipfile
from collections import defaultdict
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import httpx  # noqa: E402
import numpy as np  # noqa: E402
from serving import free_port, wait_healthy  # noqa: E402

from core.io import Recording, Segment, save_recording  # noqa: E402

RUN_CONFIG = {"series": 1, "learner": {"iterations": 20, "rollouts_per_iteration": 4, "n_best": 4}}
TASKS = ("milk", "cereal", "box", "bottle", "peg")
KEEP = 4  # recordings an uploader keeps before deleting its oldest
FRAMES = 60


def _recording(seed: int) -> Recording:
    """A small valid recording: 2 s hand path, three event bursts, a 48x64 video, labels."""
    rng = np.random.default_rng(seed)
    t = np.arange(0, (FRAMES - 1) / 30.0 + 1e-9, 0.01)
    position = np.stack([np.sin(t), np.cos(t), 0.1 * t], 1) + 1e-3 * rng.normal(size=(len(t), 3))
    events = np.zeros(FRAMES, np.uint8)
    events[[5, FRAMES // 2, FRAMES - 5]] = 1
    rgb = np.zeros((FRAMES, 48, 64, 3), np.uint8)
    for k in range(FRAMES):
        rgb[k, :, : 1 + (k + seed) % 64] = (200, 40, 40)
    third = FRAMES // 3
    labels = (Segment("reach", 0, third), Segment("pour", third, 2 * third),
              Segment("withdraw", 2 * third, FRAMES))
    return Recording(id=f"soak-{seed}", task=TASKS[seed % len(TASKS)], source="generated",
                     fps=30.0, frame_count=FRAMES, labels=labels, label_source="ground_truth",
                     t=t, position=position, object_position=np.array([0.4, 0.1, 0.0]),
                     events=events, rgb=rgb)


def _zips(root: Path, count: int) -> list[bytes]:
    out = []
    for seed in range(count):
        folder = save_recording(root, _recording(seed))
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w") as zf:
            for p in sorted(folder.iterdir()):
                zf.write(p, f"rec/{p.name}")
        out.append(buf.getvalue())
    return out


def _rss_mb(pid: int) -> float:
    """Resident set size of a process [MB] (psutil if present, else /proc)."""
    try:
        import psutil

        return psutil.Process(pid).memory_info().rss / 2**20
    except ImportError:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    raise SystemExit(f"cannot read the memory of process {pid}")


def _start_server(data: Path, recordings: Path, executor: str,
                  log_path: Path) -> tuple[subprocess.Popen, str]:
    port = free_port()
    exe = Path(sys.executable).with_name("apprentice")
    log = open(log_path, "wb")  # noqa: SIM115 (closed with the process)
    proc = subprocess.Popen(
        [str(exe), "serve", "--port", str(port), "--studio-port", str(free_port()),
         "--data", str(data), "--recordings", str(recordings), "--no-build-data",
         "--executor", executor],
        stdout=log, stderr=subprocess.STDOUT,
        env={**os.environ, "MUJOCO_GL": "egl", "APPRENTICE_STUDIO": "0"})
    base = f"http://127.0.0.1:{port}"
    wait_healthy(proc, base, log_path)
    return proc, base


class Tally:
    """Requests, latencies and errors per operation; runs started and how they ended."""

    def __init__(self) -> None:
        self.latency: dict[str, list[float]] = defaultdict(list)
        self.errors: dict[str, list[str]] = defaultdict(list)
        self.runs: list[str] = []

    async def call(self, client: httpx.AsyncClient, op: str, method: str, url: str,
                   expect: int, **kwargs: object) -> httpx.Response | None:
        """One request; a status other than ``expect`` or a transport error is an error."""
        t0 = time.perf_counter()
        try:
            r = await client.request(method, url, **kwargs)
        except httpx.HTTPError as exc:
            self.errors[op].append(f"{method} {url}: {type(exc).__name__} {exc}")
            return None
        self.latency[op].append(time.perf_counter() - t0)
        if r.status_code != expect:
            self.errors[op].append(f"{method} {url}: {r.status_code} {r.text[:200]}")
            return None
        return r

    def check(self, op: str, ok: bool, what: str) -> None:
        """Count a wrong answer (right status, wrong content) as an error."""
        if not ok:
            self.errors[op].append(what)

    @property
    def requests(self) -> int:
        return sum(len(v) for v in self.latency.values()) + sum(
            len(v) for v in self.errors.values())

    @property
    def error_count(self) -> int:
        return sum(len(v) for v in self.errors.values())


def _segments(rng: random.Random) -> list[dict]:
    a = rng.randrange(5, FRAMES // 2)
    b = rng.randrange(a + 1, FRAMES)
    return [{"action": "reach", "start": 0, "end": a}, {"action": "pour", "start": a, "end": b},
            {"action": "withdraw", "start": b, "end": FRAMES}]


async def _uploader(base: str, zips: list[bytes], until: float, tally: Tally, k: int) -> None:
    rng = random.Random(k)
    mine: list[str] = []
    async with httpx.AsyncClient(base_url=base, timeout=60) as client:
        while time.monotonic() < until:
            r = await tally.call(client, "upload", "POST", "/api/recordings", 201,
                                 files={"files": ("rec.zip", rng.choice(zips))})
            if r is None:
                continue
            rid = r.json()["id"]
            mine.append(rid)
            r = await tally.call(client, "get", "GET", f"/api/recordings/{rid}", 200)
            if r is not None:
                tally.check("get", r.json()["frames"] == FRAMES, f"{rid}: frames")
            for _ in range(3):
                segments = _segments(rng)
                await tally.call(client, "labels_put", "PUT", f"/api/recordings/{rid}/labels",
                                 200, json={"segments": segments})
                r = await tally.call(client, "labels_get", "GET",
                                     f"/api/recordings/{rid}/labels", 200)
                if r is not None:
                    got = [{k: s[k] for k in ("action", "start", "end")}
                           for s in r.json()["segments"]]
                    tally.check("labels_get", got == segments, f"{rid}: labels {got}")
            while len(mine) > KEEP:
                old = mine.pop(0)
                await tally.call(client, "delete", "DELETE", f"/api/recordings/{old}", 204)
                await tally.call(client, "get", "GET", f"/api/recordings/{old}", 404)
        for old in mine:  # leave nothing behind
            await tally.call(client, "delete", "DELETE", f"/api/recordings/{old}", 204)


async def _reader(base: str, until: float, tally: Tally) -> None:
    async with httpx.AsyncClient(base_url=base, timeout=60) as client:
        while time.monotonic() < until:
            await tally.call(client, "list", "GET", "/api/recordings", 200,
                             params={"limit": 50})
            await tally.call(client, "runs", "GET", "/api/runs", 200)
            await tally.call(client, "health", "GET", "/api/health", 200)
            await asyncio.sleep(0.05)


async def _runner(base: str, until: float, tally: Tally) -> None:
    async with httpx.AsyncClient(base_url=base, timeout=120) as client:
        while time.monotonic() < until:
            r = await tally.call(client, "run_start", "POST", "/api/runs", 202,
                                 json={"experiment": "via-point", "config": RUN_CONFIG})
            if r is None:
                await asyncio.sleep(1)
                continue
            run_id = r.json()["id"]
            tally.runs.append(run_id)
            steps, end = await _follow(client, run_id, tally)
            tally.check("run_sse", steps == list(range(1, len(steps) + 1)) and len(steps) > 0,
                        f"{run_id}: progress steps {steps[:5]}...")
            tally.check("run_sse", end == "done", f"{run_id}: ended {end}")
            r = await tally.call(client, "run_get", "GET", f"/api/runs/{run_id}", 200)
            if r is not None:
                run = r.json()
                tally.check("run_get", run["status"] == "done" and run["events"] == len(steps)
                            and run["result"] is not None,
                            f"{run_id}: {run['status']} {run['error']}")


async def _follow(client: httpx.AsyncClient, run_id: str, tally: Tally) -> tuple[list[int], str]:
    """Read a run's SSE stream to its end event: the progress steps and the final status."""
    steps, end, event = [], "", ""
    t0 = time.perf_counter()
    try:
        async with client.stream("GET", f"/api/runs/{run_id}/events") as r:
            if r.status_code != 200:
                tally.errors["run_sse"].append(f"{run_id}: SSE {r.status_code}")
                return steps, end
            async for line in r.aiter_lines():
                if line.startswith("event:"):
                    event = line.partition(":")[2].strip()
                elif line.startswith("data:"):
                    data = json.loads(line.partition(":")[2])
                    if event == "progress":
                        steps.append(int(data["step"]) if "step" in data else -1)
                    elif event == "end":
                        end = data["status"]
                        break
    except httpx.HTTPError as exc:
        tally.errors["run_sse"].append(f"{run_id}: {type(exc).__name__}")
        return steps, end
    tally.latency["run_sse"].append(time.perf_counter() - t0)
    return steps, end


async def _sample_rss(pid: int, until: float, every: float, out: list[float]) -> None:
    while time.monotonic() < until:
        await asyncio.sleep(every)
        out.append(_rss_mb(pid))


async def _phase(base: str, zips: list[bytes], seconds: float, tally: Tally,
                 uploaders: int, readers: int, runners: int, pid: int,
                 rss: list[float]) -> None:
    until = time.monotonic() + seconds
    await asyncio.gather(
        *(_uploader(base, zips, until, tally, k) for k in range(uploaders)),
        *(_reader(base, until, tally) for _ in range(readers)),
        *(_runner(base, until, tally) for _ in range(runners)),
        _sample_rss(pid, until, max(seconds / 12, 1.0), rss))


def _run_outcomes(base: str, run_ids: list[str]) -> dict[str, int]:
    statuses: dict[str, int] = defaultdict(int)
    for run_id in run_ids:
        r = httpx.get(f"{base}/api/runs/{run_id}", timeout=30)
        statuses[r.json()["status"] if r.status_code == 200 else "lost"] += 1
    return statuses


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="about 30 s instead of 3 min")
    ap.add_argument("--seconds", type=float, default=180.0, help="length of the soak [s]")
    ap.add_argument("--executor", choices=("local", "ray"), default="local")
    ap.add_argument("--uploaders", type=int, default=3)
    ap.add_argument("--readers", type=int, default=2)
    ap.add_argument("--runners", type=int, default=2)
    ap.add_argument("--log", type=Path, default=None, help="keep the server's log here")
    args = ap.parse_args()
    seconds = 30.0 if args.quick else args.seconds
    warmup = min(20.0, 0.2 * seconds)
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "recordings").mkdir()
        zips = _zips(root / "sources", 6)
        log = args.log or root / "server.log"
        proc, base = _start_server(root / "data", root / "recordings", args.executor, log)
        try:
            warm, tally, timeline = Tally(), Tally(), []
            workers = (args.uploaders, args.readers, args.runners, proc.pid)
            asyncio.run(_phase(base, zips, warmup, warm, *workers, []))
            rss0 = _rss_mb(proc.pid)
            t0 = time.monotonic()
            asyncio.run(_phase(base, zips, seconds - warmup, tally, *workers, timeline))
            elapsed = time.monotonic() - t0
            rss1 = _rss_mb(proc.pid)
            outcomes = _run_outcomes(base, warm.runs + tally.runs)
            left = httpx.get(f"{base}/api/recordings", params={"source": "uploaded"},
                             timeout=30).json()["total"]
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=60)
    _print(warm, tally, elapsed, [rss0, *timeline, rss1], outcomes, left)


def _print(warm: Tally, tally: Tally, elapsed: float, rss: list[float],
           outcomes: dict[str, int], left: int) -> None:
    rss0, rss1 = rss[0], rss[-1]
    print(f"{'operation':>12} {'requests':>9} {'errors':>7} {'p50 ms':>8} {'p99 ms':>9}")
    for op in sorted(set(tally.latency) | set(tally.errors)):
        lat = np.asarray(tally.latency[op]) * 1000
        p50, p99 = (float(np.percentile(lat, q)) if lat.size else float("nan") for q in (50, 99))
        n = len(tally.latency[op]) + len(tally.errors[op])
        print(f"{op:>12} {n:>9} {len(tally.errors[op]):>7} {p50:>8.1f} {p99:>9.1f}")
    for op, errs in {**warm.errors, **tally.errors}.items():
        for e in errs[:5]:
            print(f"error {op}: {e}")
    started = len(warm.runs) + len(tally.runs)
    done, failed = outcomes.get("done", 0), outcomes.get("failed", 0)
    lost = started - done - failed - outcomes.get("cancelled", 0)
    print(f"measured {elapsed:.0f} s after a warm-up; {tally.requests / elapsed:.1f} requests/s")
    print(f"server RSS after warm-up {rss0:.1f} MB, at the end {rss1:.1f} MB "
          f"(growth {rss1 - rss0:+.1f} MB)")
    print("server RSS over the measured time [MB]: " + " ".join(f"{v:.0f}" for v in rss))
    print(f"runs: started {started}, done {done}, failed {failed}, not finished {lost}; "
          f"uploaded recordings left {left}")
    errors = warm.error_count + tally.error_count + lost + (left != 0)
    print(json.dumps({"bench": "soak", "requests": warm.requests + tally.requests,
                      "errors": errors, "rss_growth_mb": round(rss1 - rss0, 1),
                      "runs_done": done, "runs_failed": failed}))


if __name__ == "__main__":
    main()
