"""Load on the REST API: 50 concurrent clients on two GET routes, plus the SSE rate of a run.

The server is a real uvicorn (one worker, httptools + uvloop, access log off) running
``server.app.create_app`` with the studio on, in its own process on loopback ports, with its own
data folder and the embedded recordings. The clients are httpx ``AsyncClient``s on one asyncio
loop in *this* process, which competes with the server for the same 2 cores: the client's own
CPU time is reported beside the server's.

Two client models, each run ``--repeats`` times (the median is reported, the spread beside it):

- closed loop: 50 clients, each sends its next request as soon as the last one is answered (the
  most load the client can make; latency is then mostly queueing behind the other 49);
- paced: 50 clients, each polling at ``--rate`` requests/s (like 50 open studio tabs polling);
  latency is counted from the moment a request was due, so a late send counts as waiting.

Requests alternate between ``GET /api/recordings`` and ``GET /api/runs/{id}`` of a finished run
(with its result). One more closed-loop pass hits a run that is computing (its worker process
takes a core). Then the SSE stream of a fresh running run is read to its end: events per second
as the run makes them, and whether every stored event arrived.

Usage: python bench/api_load.py [--quick] [--clients 50] [--seconds 10] [--rate 5] [--repeats 3]
Last line: {"bench": "server", "p50_ms", "p99_ms", "rps", "errors", "sse_events_per_s", ...};
p50/p99/rps there are the paced model's medians; the closed-loop ones are ``closed_*``.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import signal
import ssl
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import httpx  # noqa: E402
import numpy as np  # noqa: E402
from serving import free_port, wait_healthy  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
SHORT_RUN = {"experiment": "via-point",
             "config": {"series": 1, "learner": {"iterations": 5, "rollouts_per_iteration": 4}}}
_TLS = ssl.create_default_context()  # one for all clients (each would load the CA file)
_WINDOW: list[float] = []  # [start, end] of the current measuring window (perf_counter)
LONG_RUN = {"experiment": "via-point",
            "config": {"series": 2, "learner": {"iterations": 150, "rollouts_per_iteration": 10}}}


@dataclass(frozen=True)
class Phase:
    """The figures of one load pass."""

    model: str
    requests: int
    seconds: float
    p50_ms: float
    p99_ms: float
    p99_sent_ms: float  # p99 counted from the moment a request really went out [ms]
    errors: int
    client_cpu: float  # client process CPU time / wall time [cores]
    server_cpu: float  # server process CPU time / wall time [cores]
    server_ms: float  # server process CPU time per answered request [ms]

    @property
    def rps(self) -> float:
        """Answered requests per second."""
        return self.requests / self.seconds


# -- the server ----------------------------------------------------------------------------------


def _serve(port: int, studio_port: int, data: Path) -> None:
    """Child process: the app under uvicorn as the bench measures it."""
    # The repository goes first so that ``server`` is the package;
    # bench/ stays on the path for the run workers, which re-import this file as __mp_main__.
    sys.path.insert(0, str(REPO))
    import uvicorn

    from server.app import create_app
    from server.config import Settings

    settings = Settings(port=port, studio_port=studio_port, data_dir=data)
    uvicorn.run(create_app(settings), host="127.0.0.1", port=port, workers=1, http="httptools",
                loop="uvloop", access_log=False, log_level="warning")


def _start_server(data: Path) -> tuple[subprocess.Popen, str]:
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, __file__, "--serve", str(port), str(free_port()), str(data)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO,
        env={**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(REPO)})
    base = f"http://127.0.0.1:{port}"
    wait_healthy(proc, base)
    return proc, base


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _wait_done(base: str, run_id: str, timeout: float = 120.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        run = httpx.get(f"{base}/api/runs/{run_id}").json()
        if run["status"] not in ("queued", "running"):
            return run
        time.sleep(0.2)
    raise SystemExit(f"run {run_id} did not finish in {timeout} s")


# -- the clients ---------------------------------------------------------------------------------


async def _client(base: str, paths: list[str], ready: asyncio.Barrier, seconds: float,
                  period: float, lat: list[tuple[float, float]], errors: list[str], k: int
                  ) -> None:
    async with httpx.AsyncClient(base_url=base, timeout=10, verify=_TLS) as client:
        await client.get(paths[0])  # connect before the window opens
        if await ready.wait() == 0:
            _WINDOW[:] = [time.perf_counter(), time.perf_counter() + seconds]
        await ready.wait()  # the window is set
        await _requests(client, paths, (_WINDOW[0], _WINDOW[1]), period, lat, errors, k)


async def _requests(client: httpx.AsyncClient, paths: list[str], window: tuple[float, float],
                    period: float, lat: list[tuple[float, float]], errors: list[str], k: int
                    ) -> None:
    i, until = k, window[1]
    due = window[0] + period * (k * 0.618034 % 1.0)  # paced clients start staggered
    while due < until:
        if period:
            await asyncio.sleep(max(0.0, due - time.perf_counter()))
        sent = time.perf_counter()
        path = paths[i % len(paths)]
        i += 1
        try:
            r = await client.get(path)
            if r.status_code != 200:
                errors.append(f"{path}: {r.status_code}")
        except httpx.HTTPError as exc:
            errors.append(f"{path}: {type(exc).__name__}")
        else:  # from when it was due (paced) or sent (closed loop), and from when it was sent
            now = time.perf_counter()
            lat.append((now - (due if period else sent), now - sent))
        due = due + period if period else time.perf_counter()


async def _load(base: str, paths: list[str], clients: int, seconds: float, rate: float
                ) -> tuple[np.ndarray, list[str]]:
    lat: list[tuple[float, float]] = []
    errors: list[str] = []
    period = 1.0 / rate if rate else 0.0
    ready = asyncio.Barrier(clients)  # every client connected, then the window opens
    await asyncio.gather(*(_client(base, paths, ready, seconds, period, lat, errors, k)
                           for k in range(clients)))
    return np.asarray(lat), errors


def _phase(model: str, base: str, pid: int, paths: list[str], clients: int, seconds: float,
           rate: float) -> Phase:
    c0, s0, t0 = time.process_time(), _cpu_seconds(pid), time.perf_counter()
    lat, errors = asyncio.run(_load(base, paths, clients, seconds, rate))
    wall, server = time.perf_counter() - t0, _cpu_seconds(pid) - s0
    p50, p99 = (float(np.percentile(lat[:, 0], q) * 1000) for q in (50, 99))
    p99_sent = float(np.percentile(lat[:, 1], 99) * 1000)
    return Phase(model, len(lat), seconds, p50, p99, p99_sent, len(errors),
                 (time.process_time() - c0) / wall, server / wall, 1000 * server / len(lat))


def _sse(base: str, run_id: str, timeout: float) -> tuple[float, int, int]:
    """Read a running run's stream to its end: (events/s, events received, events stored)."""
    count, t0 = 0, time.perf_counter()
    with httpx.stream("GET", f"{base}/api/runs/{run_id}/events", timeout=30) as r:
        for line in r.iter_lines():
            if line.startswith("event: progress"):
                count += 1
            if line.startswith("event: end") or time.perf_counter() - t0 > timeout:
                break
    rate = count / (time.perf_counter() - t0)
    stored = httpx.get(f"{base}/api/runs/{run_id}").json()["events"]
    return rate, count, stored


# -- report --------------------------------------------------------------------------------------


def _median(phases: list[Phase], name: str) -> float:
    return float(np.median([getattr(p, name) for p in phases]))


def _spread(phases: list[Phase], name: str) -> str:
    values = [getattr(p, name) for p in phases]
    return f"{min(values):.1f}-{max(values):.1f}"


def _table(groups: dict[str, list[Phase]], clients: int) -> None:
    print(f"{'client model':<34} {'n':>2} {'requests':>9} {'p50 ms':>8} {'p50 range':>12} "
          f"{'p99 ms':>8} {'p99 range':>13} {'p99 sent':>8} {'rps':>7} {'rps range':>13} "
          f"{'errors':>6} "
          f"{'client cpu':>10} {'server cpu':>10} {'server ms/req':>13}")
    for label, phases in groups.items():
        print(f"{label:<34} {len(phases):>2} {sum(p.requests for p in phases):>9} "
              f"{_median(phases, 'p50_ms'):>8.1f} {_spread(phases, 'p50_ms'):>12} "
              f"{_median(phases, 'p99_ms'):>8.1f} {_spread(phases, 'p99_ms'):>13} "
              f"{_median(phases, 'p99_sent_ms'):>8.1f} "
              f"{_median(phases, 'rps'):>7.0f} {_spread(phases, 'rps'):>13} "
              f"{sum(p.errors for p in phases):>6} {_median(phases, 'client_cpu'):>10.2f} "
              f"{_median(phases, 'server_cpu'):>10.2f} {_median(phases, 'server_ms'):>13.3f}")
    print(f"({clients} clients, one httpx AsyncClient and connection each, all on one asyncio "
          "loop in the bench process; cpu = CPU seconds per wall second of the client process "
          "and of the server process, on 2 shared cores; server ms/req = server CPU time per "
          "answered request; p99 sent = p99 from the moment the request went out, which for "
          "the paced model leaves out how late the starved client loop sent it)")


def main() -> None:
    if len(sys.argv) == 5 and sys.argv[1] == "--serve":
        _serve(int(sys.argv[2]), int(sys.argv[3]), Path(sys.argv[4]))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rate", type=float, default=5.0, help="paced model: requests/s a client")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    seconds, repeats = (3.0, 1) if args.quick else (args.seconds, args.repeats)
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        proc, base = _start_server(Path(tmp) / "data")
        try:
            done = httpx.post(f"{base}/api/runs", json=SHORT_RUN).json()
            finished = _wait_done(base, done["id"])
            if finished["status"] != "done":
                raise SystemExit(f"the warm-up run {finished['status']}: {finished['error']}")
            n_rec = httpx.get(f"{base}/api/recordings").json()["total"]
            paths = ["/api/recordings", f"/api/runs/{done['id']}"]
            closed_label = "closed loop (back to back)"
            paced_label = f"paced ({args.rate:g} req/s a client)"
            groups: dict[str, list[Phase]] = {closed_label: [], paced_label: []}
            for _ in range(repeats):
                groups[closed_label].append(
                    _phase("closed", base, proc.pid, paths, args.clients, seconds, 0.0))
                groups[paced_label].append(
                    _phase("paced", base, proc.pid, paths, args.clients, seconds, args.rate))
            busy = httpx.post(f"{base}/api/runs", json=LONG_RUN).json()
            busy_paths = ["/api/recordings", f"/api/runs/{busy['id']}"]
            groups["closed loop, a run computing"] = [
                _phase("closed", base, proc.pid, busy_paths, args.clients, seconds, 0.0)]
            httpx.delete(f"{base}/api/runs/{busy['id']}")
            _wait_done(base, busy["id"])
            live = httpx.post(f"{base}/api/runs", json=LONG_RUN).json()
            sse, received, stored = _sse(base, live["id"], timeout=60.0 if args.quick else 120.0)
            httpx.delete(f"{base}/api/runs/{live['id']}")
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=30)
    _table(groups, args.clients)
    print(f"SSE of a running via-point run: {sse:.1f} events/s, {received} received of "
          f"{stored} stored; {n_rec} recordings listed; load average before: {load_before:.2f}")
    print(f"The JSON line's p50_ms, p99_ms and rps are the medians of the {paced_label} rows; "
          "closed_* are the closed-loop ones.")
    closed, paced = groups[closed_label], groups[paced_label]
    errors = sum(p.errors for ps in groups.values() for p in ps)
    print(json.dumps({
        "bench": "server", "p50_ms": round(_median(paced, "p50_ms"), 2),
        "p99_ms": round(_median(paced, "p99_ms"), 2), "rps": round(_median(paced, "rps"), 1),
        "errors": errors, "sse_events_per_s": round(sse, 2), "model": f"paced {args.rate:g}/s",
        "closed_p50_ms": round(_median(closed, "p50_ms"), 2),
        "closed_p99_ms": round(_median(closed, "p99_ms"), 2),
        "closed_rps": round(_median(closed, "rps"), 1),
        "server_cpu_ms_per_request": round(_median(closed, "server_ms"), 3),
        "p99_ms_range": _spread(paced, "p99_ms"),
        "p99_from_send_ms": round(_median(paced, "p99_sent_ms"), 2),
        "closed_p99_ms_range": _spread(closed, "p99_ms"),
        "closed_rps_range": _spread(closed, "rps"), "repeats": repeats, "clients": args.clients,
        "seconds": seconds, "recordings": n_rec, "sse_received": received,
        "sse_stored": stored}))


if __name__ == "__main__":
    main()
