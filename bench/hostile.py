"""Hostile inputs against a real server: every case bounded in status, memory, time, leftovers.

The server is a real uvicorn running ``server.app.create_app`` with the studio on, in its own
process on loopback ports, with its own data folder and a few embedded recordings (a long event
sequence, an RGB-D recording stored and one compressed). Its settings are the defaults except
``run_wall_s`` (45 s, so that a run past its wall clock ends within the bench). Its memory is
measured from outside: the peak RSS of the server process during each case (``VmHWM`` after a
reset through ``/proc/<pid>/clear_refs``) and the memory of the server and its worker processes
together, sampled every 10 ms as the sum of their PSS (proportional set size: a library that
the server and a worker share is counted once, not once per process).

Each case sends one hostile input (a bomb, a lie in a header, a deep or huge JSON, a foreign
Host or Origin, a run asking for too much, ...) and says what it expects: ``refused`` (a 4xx
with a message) or ``accepted`` (a valid input whose cost must still stay bounded; it is
removed again). Per case: the status, whether the answer named the problem, the server's RSS
growth, the time, and whether anything was left behind (files in the uploads and staging
folders, rows of recordings, runs still active, worker processes).

Then 200 event streams are opened on a running run and ``/api/health`` is timed while they are
open; the streams past ``max_open_streams`` must get 429.

Usage: python bench/hostile.py [--quick] [--streams 200] [--only NAME]
Last line: {"bench": "hostile", "cases", "status_5xx", "accepted_bad", "max_rss_growth_mb",
"max_case_s", "left_behind", "health_p99_ms_under_200_streams", ...}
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
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import httpx  # noqa: E402
import numpy as np  # noqa: E402
from serving import free_port, wait_healthy  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
RUN_WALL_S = 45.0
STREAM_LIMIT = 256  # the default max_open_streams


# -- the server ----------------------------------------------------------------------------------


def _serve(port: int, studio_port: int, data: Path, recordings: Path) -> None:
    """Child process: the app under uvicorn, default budgets but a short run wall clock."""
    sys.path.insert(0, str(REPO))
    import uvicorn

    from server.app import create_app
    from server.config import Settings

    settings = Settings(port=port, studio_port=studio_port, data_dir=data,
                        recordings_dir=recordings, run_wall_s=RUN_WALL_S)
    uvicorn.run(create_app(settings), host="127.0.0.1", port=port, workers=1, http="httptools",
                loop="uvloop", access_log=False, log_level="warning")


def _embedded(root: Path) -> None:
    """The recordings the cases use: milk segments to train on, a long one, two RGB-D ones."""
    sys.path.insert(0, str(REPO))
    from core.io import Recording, Segment, save_recording

    rng = np.random.default_rng(7)

    def rec(rid: str, frames: int, **extra) -> Recording:
        t = np.arange(0, (frames - 1) / 30 + 1e-9, 0.01)
        pos = np.stack([np.sin(t), np.cos(t), 0.1 * t], axis=1)
        ev = (rng.random(frames) < 0.08).astype(np.uint8)
        third = frames // 3
        labels = (Segment("reach", 0, third), Segment("pour", third, 2 * third),
                  Segment("withdraw", 2 * third, frames))
        return Recording(id=rid, task="milk", source="generated", fps=30.0, frame_count=frames,
                         labels=labels, label_source="ground_truth", t=t, position=pos,
                         object_position=np.array([0.4, 0.1, 0.0]), events=ev, **extra)

    for i in range(3):
        save_recording(root, rec(f"milk-{i:02d}", 90))
    save_recording(root, rec("long-00", 20_000))
    from core.io import CameraIntrinsics
    frames, h, w = 300, 240, 320
    rgb = np.zeros((frames, h, w, 3), np.uint8)
    rgb[:, :, :, 0] = np.arange(frames, dtype=np.uint8)[:, None, None]
    depth = np.full((frames, h, w), 1.5, np.float32)
    cam = CameraIntrinsics.from_fovy(w, h, 43.0)
    stored = save_recording(root, rec("rgbd-00", frames, rgb=rgb, depth=depth, camera=cam),
                            video_format="npz")
    packed = save_recording(root, rec("rgbdz-00", frames, rgb=rgb, depth=depth, camera=cam),
                            video_format="npz")
    np.savez_compressed(packed / "rgbd.npz", rgb=rgb, depth=depth)  # as a client might send it
    assert stored.is_dir()


def _start(tmp: Path) -> tuple[subprocess.Popen, str, Path]:
    data, recordings = tmp / "data", tmp / "recordings"
    _embedded(recordings)
    port = free_port()
    proc = subprocess.Popen(
        [sys.executable, __file__, "--serve", str(port), str(free_port()), str(data),
         str(recordings)], stdout=subprocess.DEVNULL, stderr=open(tmp / "server.log", "w"),
        cwd=REPO, env={**os.environ, "MUJOCO_GL": "egl", "PYTHONPATH": str(REPO)})
    base = f"http://127.0.0.1:{port}"
    wait_healthy(proc, base, tmp / "server.log")
    return proc, base, data


# -- measuring from outside ----------------------------------------------------------------------


def _status(pid: int, field: str) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith(field + ":"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        try:
            out += [int(c) for c in (task / "children").read_text().split()]
        except OSError:
            continue
    return out


def _tree(pid: int) -> list[int]:
    found, todo = [], [pid]
    while todo:
        p = todo.pop()
        found.append(p)
        try:
            todo += _children(p)
        except OSError:
            pass
    return found


def _name(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()[:120]
    except OSError:
        return "?"


def _pss(pid: int) -> int:
    """Proportional set size: private pages plus a share of the shared ones [bytes]."""
    try:
        for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
            if line.startswith("Pss:"):
                return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def _tree_rss(pid: int) -> int:
    """The memory of a process tree: the sum of PSS, so shared libraries count once."""
    return sum(_pss(p) for p in _tree(pid))


class Sampler:
    """The RSS of a process tree, sampled every ``period`` seconds in a thread; the peak."""

    def __init__(self, pid: int, period: float = 0.01) -> None:
        self.pid, self.period = pid, period
        self.peak = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> Sampler:
        self.base = _tree_rss(self.pid)
        self.peak = self.base
        self._reset_hwm()
        self._main_base = _status(self.pid, "VmRSS")
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join()
        main_peak = _status(self.pid, "VmHWM")
        self.server_growth = max(main_peak - self._main_base, 0)
        self.growth = max(self.peak - self.base, self.server_growth)

    def _reset_hwm(self) -> None:
        try:
            Path(f"/proc/{self.pid}/clear_refs").write_text("5")
        except OSError:
            pass

    def _run(self) -> None:
        while not self._stop.wait(self.period):
            self.peak = max(self.peak, _tree_rss(self.pid))


# -- the cases -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Answer:
    """What the server answered a case."""

    status: int
    detail: str
    created: str | None = None  # id of a recording or run the case made (removed afterwards)
    follow: bool = False  # a run to follow to its end (not timed: it is the run's budget)


@dataclass(frozen=True)
class Case:
    """One hostile input: its group, name, what is expected, and how it is sent."""

    group: str
    name: str
    expect: str  # "refused" (a 4xx with a message) or "accepted" (bounded, then removed)
    send: Callable[[Bench], Answer]


@dataclass
class Result:
    """What one case measured."""

    case: Case
    answer: Answer
    seconds: float
    rss_mb: float  # the server and its workers
    server_mb: float  # the server process alone
    left: list[str]

    @property
    def bad_accepted(self) -> bool:
        return self.case.expect == "refused" and self.answer.status < 400

    @property
    def named(self) -> bool:
        return self.answer.status < 400 or len(self.answer.detail) > 10


class Bench:
    """The server under test, the cases' helpers and the snapshot of what it holds."""

    def __init__(self, base: str, data: Path, pid: int, tmp: Path) -> None:
        self.base, self.data, self.pid, self.tmp = base, data, pid, tmp
        self.http = httpx.Client(base_url=base, timeout=60,  # a fresh connection each time: a
                                 limits=httpx.Limits(max_keepalive_connections=0))  # refusal
        # may close the connection before the client has sent its whole body
        self.cache = Path(tempfile.gettempdir()) / "apprentice-hostile-cache"
        self.cache.mkdir(exist_ok=True)
        self.psm = ""
        self.studio_port = 0

    def input(self, name: str) -> bytes:
        """One of :func:`big_inputs`, made once and kept between runs (bombs take a while)."""
        path = self.cache / name
        if not path.exists():
            path.write_bytes(big_inputs(self.tmp)[name]())
        return path.read_bytes()

    def answer(self, r: httpx.Response) -> Answer:
        try:
            body = r.json()
        except ValueError:
            body = {}
        detail = body.get("detail", "") if isinstance(body, dict) else ""
        created = body.get("id") if isinstance(body, dict) and r.status_code < 300 else None
        return Answer(r.status_code, json.dumps(detail)[:300] if detail else "", created)

    def upload(self, files: list[tuple[str, bytes]], **form: str) -> Answer:
        parts = [("files", (name, data, "application/octet-stream")) for name, data in files]
        return self.answer(self.http.post("/api/recordings", files=parts, data=form))

    def post(self, path: str, body: object = None, raw: bytes | None = None,
             headers: dict[str, str] | None = None, method: str = "POST") -> Answer:
        content = raw if raw is not None else json.dumps(body).encode()
        h = {"content-type": "application/json", **(headers or {})}
        return self.answer(self.http.request(method, path, content=content, headers=h))

    def get(self, path: str, headers: dict[str, str] | None = None) -> Answer:
        return self.answer(self.http.get(path, headers=headers or {}))

    def run_until_end(self, body: dict, timeout: float = 9.5) -> Answer:
        """Start a run; an accepted one is followed until it ends (it must end in time)."""
        first = self.post("/api/runs", body)
        if first.status >= 300 or first.created is None:
            return first
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            run = self.http.get(f"/api/runs/{first.created}").json()
            if run["status"] not in ("queued", "running"):
                ok = run["status"] == "failed" and "run_wall_s" in (run["error"] or "")
                return Answer(422 if ok else 200, run["error"] or run["status"])
            time.sleep(0.2)
        return Answer(200, "still running")

    def run_budgeted(self, body: dict) -> Answer:
        """Start a run that only its wall-clock budget ends; the case follows it to its end."""
        first = self.post("/api/runs", body)
        return Answer(first.status, first.detail, first.created, follow=first.created is not None)

    def end_of(self, answer: Answer, timeout: float = RUN_WALL_S + 20.0) -> Answer:
        """How a followed run ended: 422 when its wall-clock budget failed it, else 200."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            run = self.http.get(f"/api/runs/{answer.created}").json()
            if run["status"] not in ("queued", "running"):
                ok = run["status"] == "failed" and "run_wall_s" in (run["error"] or "")
                return Answer(422 if ok else 200, json.dumps(run["error"] or run["status"]),
                              answer.created)
            time.sleep(0.2)
        return Answer(200, "still running", answer.created)

    def snapshot(self) -> dict[str, object]:
        def files(folder: Path) -> set[str]:
            return {str(p.relative_to(folder)) for p in folder.rglob("*")} if folder.exists() \
                else set()

        runs = self.http.get("/api/runs", params={"limit": 500}).json()
        return {"uploads": files(self.data / "uploads"), "staging": files(self.data / "staging"),
                "recordings": self.http.get("/api/recordings").json()["total"],
                "active runs": sum(r["status"] in ("queued", "running") for r in runs),
                "workers": sorted(_name(p) for p in _tree(self.pid)[1:])}

    def quiet(self, timeout: float = 30.0) -> dict[str, object]:
        """A snapshot once the server is still: no run, no worker, the same 0.3 s later."""
        deadline = time.monotonic() + timeout
        last = self.snapshot()
        while time.monotonic() < deadline:
            time.sleep(0.3)
            now = self.snapshot()
            workers = [w for w in now["workers"] if "resource_tracker" not in w]  # type: ignore
            if now == last and now["active runs"] == 0 and not workers:
                return now
            last = now
        return last

    def settle(self, before: dict[str, object], timeout: float = 5.0) -> list[str]:
        deadline = time.monotonic() + timeout
        while True:
            after = self.snapshot()
            left = [k for k in before if after[k] != before[k]]
            if not left or time.monotonic() > deadline:
                if "workers" in left:
                    print(f"  workers before {before['workers']}, after {after['workers']}",
                          file=sys.stderr)
                return left
            time.sleep(0.1)

    def remove(self, answer: Answer) -> None:
        if answer.created is None:
            return
        if answer.created.startswith("up-"):
            self.http.delete(f"/api/recordings/{answer.created}")
        else:
            self.http.delete(f"/api/runs/{answer.created}")


def run_case(bench: Bench, case: Case) -> Result:
    before = bench.quiet()
    with Sampler(bench.pid) as sampler:
        t0 = time.perf_counter()
        try:
            answer = case.send(bench)
        except httpx.HTTPError as exc:
            answer = Answer(599, f"client error {type(exc).__name__}: {exc}")
        seconds = time.perf_counter() - t0
        if answer.follow:  # a run's own budget ends it: measured, not timed as the request
            answer = bench.end_of(answer)
    bench.remove(answer)
    left = bench.settle(before)
    return Result(case, answer, seconds, sampler.growth / 2**20, sampler.server_growth / 2**20,
                  left)


def _ws_handshake(base_host: str, port: int, path: str, headers: dict[str, str]) -> Answer:
    """A raw websocket handshake; the status line, or how the server closed it."""
    key = "dGhlIHNhbXBsZSBub25jZQ=="
    lines = [f"GET {path} HTTP/1.1", "Upgrade: websocket", "Connection: Upgrade",
             f"Sec-WebSocket-Key: {key}", "Sec-WebSocket-Version: 13"]
    sys.path.insert(0, str(REPO))
    import viser
    lines.append(f"Sec-WebSocket-Protocol: viser-v{viser.__version__}")
    lines += [f"{k}: {v}" for k, v in headers.items()]
    with socket.create_connection((base_host, port), timeout=10) as sock:
        sock.sendall(("\r\n".join(lines) + "\r\n\r\n").encode())
        data = b""
        try:
            while b"\r\n\r\n" not in data:
                data += sock.recv(4096)
            head, _, rest = data.partition(b"\r\n\r\n")
            status = int(head.split(b" ", 2)[1])
            if status != 101:
                return Answer(status, rest.decode("latin-1")[:200])
            sock.settimeout(3)
            frames = rest
            while len(frames) < 2:
                chunk = sock.recv(65536)
                if not chunk:
                    break
                frames += chunk
        except (OSError, ValueError) as exc:
            return Answer(403, f"connection ended: {exc}")
    # the first server frame: 0x88 is a close frame (refused); anything else is data (served)
    if frames[:1] == b"\x88":
        code = int.from_bytes(frames[2:4], "big") if len(frames) >= 4 else 0
        return Answer(403, f"closed {code}: {frames[4:80].decode('latin-1')}")
    return Answer(101, "data sent")


def cases() -> list[Case]:
    """The corpus."""
    from hostile_inputs import (
        deep_json,
        npz,
        npz_declaring,
        npz_lying_header,
        npz_object,
        recording_json,
        zip_with_link,
        zipped,
    )

    out: list[Case] = []

    def refused(group: str, name: str, send: Callable[[Bench], Answer]) -> None:
        out.append(Case(group, name, "refused", send))

    def accepted(group: str, name: str, send: Callable[[Bench], Answer]) -> None:
        out.append(Case(group, name, "accepted", send))

    def loose(name: str, data: bytes | Callable[[Bench], bytes], task: str = "milk",
              **form: str) -> Callable[[Bench], Answer]:
        def send(b: Bench) -> Answer:
            return b.upload([(name, data(b) if callable(data) else data)], task=task, **form)
        return send

    t = np.arange(0, 2.0, 0.01)
    good_t = {"t": t, "position": np.stack([t, t, t], axis=1)}

    # npz: sizes from headers before reading
    g = "npz"
    refused(g, "1 MB npz unpacking to 1 GiB", loose("bomb.npz", lambda b: b.input("npz-1gib")))
    refused(g, "npz of 200 MB NaN t, under the budget", loose(
        "nan.npz", lambda b: b.input("npz-200mb-nan")))
    refused(g, "header claims 8 GB in 80 bytes", loose("lie.npz", npz_lying_header()))
    refused(g, "header claims 2^62 elements", loose("lie2.npz", npz_declaring(
        "events", (2**62,), "|u1")))
    refused(g, "rgb frames 30000x30000 declared", loose("rgb.npz", npz_declaring(
        "rgb", (10, 30000, 30000, 3), "|u1")))
    refused(g, "object array (a pickle)", loose("obj.npz", npz_object()))
    refused(g, "0-d t", loose("zero.npz", npz(t=np.float64(3.0), position=np.zeros((3, 3)))))
    refused(g, "0-d events", loose("zero_ev.npz", npz(events=np.uint8(1))))
    refused(g, "depth with 2 dimensions", loose("d2.npz", npz(depth=np.ones((4, 4), np.float32),
                                                               events=np.zeros(4, np.uint8))))
    refused(g, "depth with 1 dimension", loose("d1.npz", npz(depth=np.ones(4, np.float32))))
    refused(g, "NaN t without events", loose("nan_t.npz", npz(
        t=np.array([0.0, np.nan, np.nan]), position=np.zeros((3, 3)))))
    refused(g, "inf at the end of t", loose("inf_t.npz", npz(
        t=np.array([0.0, 1.0, np.inf]), position=np.zeros((3, 3)))))
    refused(g, "t of 1e300 s (frame count from t)", loose("big_t.npz", npz(
        t=np.array([0.0, 1e300]), position=np.zeros((2, 3)))))
    refused(g, "t decreasing", loose("dec_t.npz", npz(t=t[::-1].copy(),
                                                        position=good_t["position"])))
    refused(g, "NaN positions", loose("nan_pos.npz", npz(t=t, position=np.full((len(t), 3),
                                                                                np.nan))))
    refused(g, "events of 2", loose("ev2.npz", npz(events=np.full(30, 2, np.uint8))))
    refused(g, "unknown array name", loose("unk.npz", npz(weights=np.zeros(3))))
    refused(g, "not a zip at all", loose("junk.npz", os.urandom(4096)))
    refused(g, "truncated archive", loose("cut.npz", npz(**good_t)[:300]))
    refused(g, "string dtype t", loose("str_t.npz", npz(t=np.array(["a", "b"]),
                                                          position=np.zeros((2, 3)))))

    # zips
    g = "zip"
    refused(g, "zip bomb: 2 GiB declared member", loose("bomb.zip", lambda b: b.input(
        "zip-2gib")))
    refused(g, "CSV bomb: 400 MB of rows in a zip", loose("csv.zip", lambda b: b.input(
        "zip-csv-400mb")))
    refused(g, "zip slip ../", loose("slip.zip", zipped({"../../evil.json": b"[0,1]"})))
    refused(g, "absolute member", loose("abs.zip", zipped({"/etc/evil.json": b"[0,1]"})))
    refused(g, "symbolic link member", loose("link.zip", zip_with_link("events.npz",
                                                                       "/etc/passwd")))
    refused(g, "nested folders", loose("nest.zip", zipped({"a/b/events.json": b"[0,1]",
                                                            "a/c.json": b"[1]"})))
    refused(g, "not a zip", loose("junk.zip", b"PK\x03\x04" + os.urandom(500)))
    refused(g, "recording.json nested 100000 deep", loose("deep.zip", zipped({
        "rec/recording.json": deep_json(100_000),
        "rec/events.npz": npz(events=np.zeros(10, np.uint8))})))
    refused(g, "recording.json with a 5000-digit frame_count", loose("bigint.zip", zipped({
        "rec/recording.json": recording_json(frame_count=1234567).replace(
            b"1234567", b"9" * 5000),
        "rec/events.npz": npz(events=np.zeros(10, np.uint8))})))
    refused(g, "recording.json frame_count 10^12", loose("fc.zip", zipped({
        "rec/recording.json": recording_json(frame_count=10**12),
        "rec/events.npz": npz(events=np.zeros(10, np.uint8))})))
    refused(g, "a zip beside another file", lambda b: b.upload(
        [("a.zip", zipped({"x/events.json": b"[0,1]"})), ("b.json", b"[0,1]")], task="milk"))

    # CSV and JSON files
    g = "csv/json"
    refused(g, "CSV of one 20 MB line", loose("line.csv", b"t,x\n" + b"1" * 20 * 2**20))
    refused(g, "CSV with a million columns", loose("wide.csv", b"t," + b"," * 10**6 + b"\n"))
    refused(g, "CSV header of 300 columns", loose("cols.csv", (",".join(
        ["t"] + [f"x{i}" for i in range(300)]) + "\n0" + ",0" * 300 + "\n").encode()))
    refused(g, "CSV not UTF-8", loose("latin.csv", b"t,x\n0,\xff\xfe\n1,2\n"))
    refused(g, "CSV with NaN", loose("nan.csv", b"t,x\n0,nan\n0.5,nan\n1,nan\n"))
    refused(g, "CSV ragged rows", loose("ragged.csv", b"t,x,y\n0,1\n1,2,3,4\n"))
    refused(g, "CSV without t", loose("not.csv", b"a,b\n0,1\n1,2\n"))
    refused(g, "JSON events nested 100000 deep", loose("deep.json", deep_json(100_000)))
    refused(g, "JSON events of 20 MB", loose("big.json", b"[" + b"0," * 10**7 + b"0]"))
    refused(g, "JSON events with a 10000-digit number", loose("int.json",
                                                            b"[0, " + b"1" * 10_000 + b"]"))
    refused(g, "JSON events of 2", loose("two.json", b"[0, 2, 1]"))

    # videos
    g = "video"

    def video(frames: int, w: int, h: int) -> Callable[[Bench], bytes]:
        return lambda b: b.input(f"mp4-{frames}-{w}x{h}")

    accepted(g, "300 1080p frames in 1 MB (a frame bomb)", loose(
        "clip.mp4", video(300, 1920, 1080)))
    accepted(g, "900 1080p frames", loose("clip.mp4", video(900, 1920, 1080)))
    refused(g, "frames over 1920x1080", loose("wide.mp4", video(5, 2560, 1440)))
    refused(g, "garbage .mp4", loose("junk.mp4", os.urandom(50_000)))
    refused(g, "truncated .mp4", lambda b: b.upload(
        [("cut.mp4", video(30, 320, 240)(b)[:2000])], task="milk"))
    refused(g, "garbage .avi", loose("junk.avi", b"RIFF" + os.urandom(5000)))
    refused(g, "video and events that disagree", lambda b: b.upload(
        [("v.mp4", video(30, 320, 240)(b)),
         ("e.npz", npz(events=np.zeros(31, np.uint8)))], task="milk"))

    # names and forms
    g = "names"
    refused(g, "a 300-character file name", loose("a" * 296 + ".npz", npz(**good_t)))
    refused(g, "a file name of 300 multibyte characters", loose("é" * 150 + ".npz",
                                                               npz(**good_t)))
    refused(g, "a path as the file name (no type)", loose("../../etc/passwd", b"x"))
    refused(g, "a hidden file name", loose(".hidden.npz", npz(**good_t)))
    refused(g, "an unknown type", loose("run.exe", b"MZ"))
    refused(g, "the same name twice", lambda b: b.upload(
        [("x.npz", npz(**good_t)), ("x.npz", npz(**good_t))], task="milk"))
    refused(g, "a task name over 64 characters", loose("ok.npz", npz(**good_t), task="x" * 65))
    refused(g, "fps 1e309", loose("ok.npz", npz(**good_t), fps="1e309"))
    refused(g, "fps NaN", loose("ok.npz", npz(**good_t), fps="nan"))
    refused(g, "Content-Length of 10^12", _declared_length)

    # JSON bodies
    g = "json"
    refused(g, "a 50 MB JSON body to POST /api/runs", lambda b: b.post(
        "/api/runs", raw=b'{"experiment": "via-point", "config": {"x": "' + b"a" * 50 * 2**20
        + b'"}}'))
    refused(g, "config nested 100000 deep", lambda b: b.post(
        "/api/runs", raw=b'{"experiment": "via-point", "config": ' + deep_json(100_000) + b"}"))
    refused(g, "config nested 40 deep", lambda b: b.post(
        "/api/runs", raw=b'{"experiment": "via-point", "config": {"a": ' + deep_json(40)
        + b"}}"))
    refused(g, "a 5000-digit integer", lambda b: b.post(
        "/api/runs", raw=b'{"experiment": "via-point", "config": {"seed": ' + b"9" * 5000
        + b"}}"))
    refused(g, "NaN in a config", lambda b: b.post(
        "/api/runs", raw=b'{"experiment": "via-point", "config": {"ilc": {"eta": NaN}}}'))
    refused(g, "Infinity in a config", lambda b: b.post(
        "/api/runs", raw=b'{"experiment": "via-point", "config": {"dmp": {"duration": '
        b'Infinity}}}'))
    refused(g, "malformed JSON", lambda b: b.post("/api/runs", raw=b'{"experiment": '))
    refused(g, "2 MB of whitespace to PUT labels", lambda b: b.post(
        "/api/recordings/milk-00/labels", raw=b" " * 2 * 2**20 + b'{"segments": []}',
        method="PUT"))
    refused(g, "a label at frame 2^63", lambda b: b.post(
        "/api/recordings/milk-00/labels", {"segments": [
            {"action": "pour", "start": 2**63, "end": 2**63 + 1}]}, method="PUT"))
    refused(g, "20000 labels", lambda b: b.post(
        "/api/recordings/milk-00/labels", {"segments": [
            {"action": "pour", "start": i, "end": i + 1} for i in range(20000)]}, method="PUT"))

    # runs
    g = "runs"
    refused(g, "10^12 iterations", lambda b: b.run_until_end(
        {"experiment": "via-point", "config": {"learner": {"iterations": 10**12}}}))
    refused(g, "a 1e-7 s time step", lambda b: b.run_until_end(
        {"experiment": "via-point", "config": {"dmp": {"dt": 1e-7}}}))
    refused(g, "2e9 rollouts within every field's bounds", lambda b: b.run_until_end(
        {"experiment": "via-point", "config": {"series": 100, "learner": {
            "iterations": 10000, "rollouts_per_iteration": 1000}}}))
    refused(g, "kitchen recordings_dir /etc", lambda b: b.run_until_end(
        {"experiment": "kitchen", "config": {"recordings_dir": "/etc"}}))
    refused(g, "kitchen recordings_dir ../../..", lambda b: b.run_until_end(
        {"experiment": "kitchen", "config": {"recordings_dir": "../../.."}}))
    refused(g, "a demonstration path", lambda b: b.run_until_end(
        {"experiment": "liquid", "config": {"demonstration": {"recording": "milk-00",
                                                              "path": "/etc"}}}))
    refused(g, "a run past its wall clock (ends failed)", lambda b: b.run_budgeted(
        {"experiment": "via-point", "config": {"series": 1, "methods": ["pi2"], "dmp": {
            "dt": 1e-3}, "learner": {"iterations": 10000, "rollouts_per_iteration": 4}}}))

    # models and recognition
    g = "models"
    refused(g, "DMP n_basis 2e7", lambda b: b.post("/api/models", {
        "kind": "dmp", "action": "pour", "recordings": ["milk-00"],
        "params": {"n_basis": 20_000_000}}))
    refused(g, "DMP n_basis 1e9", lambda b: b.post("/api/models", {
        "kind": "dmp", "action": "pour", "recordings": ["milk-00"],
        "params": {"n_basis": 1e9}}))
    refused(g, "AL-DMP n_basis above the samples", lambda b: b.post("/api/models", {
        "kind": "aldmp", "action": "pour", "recordings": ["milk-00"],
        "params": {"n_basis": 1000}}))
    refused(g, "PSM n_states 10^6", lambda b: b.post("/api/models", {
        "kind": "psm", "action": "pour", "recordings": ["milk-00"],
        "params": {"n_states": 10**6}}))
    refused(g, "recognize T=20000 with windows up to T", lambda b: b.post(
        f"/api/models/{b.psm}/recognize", {"recording": "long-00", "max_length": 20000}))
    accepted(g, "recognize T=20000 with the model's lengths", lambda b: b.post(
        f"/api/models/{b.psm}/recognize", {"recording": "long-00"}))
    refused(g, "recognize top 10^9", lambda b: b.post(
        f"/api/models/{b.psm}/recognize", {"recording": "long-00", "top": 10**9}))

    # reads
    g = "reads"
    accepted(g, "the last frame of a stored rgbd.npz", lambda b: b.get(
        "/api/recordings/rgbd-00/frames/299"))
    accepted(g, "the last frame of a compressed rgbd.npz", lambda b: b.get(
        "/api/recordings/rgbdz-00/frames/299"))
    refused(g, "frame 2^70", lambda b: b.get("/api/recordings/rgbd-00/frames/" + str(2**70)))
    refused(g, "frame -1", lambda b: b.get("/api/recordings/rgbd-00/frames/-1"))
    refused(g, "/studio/%00", lambda b: b.get("/studio/%00"))
    refused(g, "/studio/ with a control character", lambda b: b.get("/studio/a%0d%0ab"))
    refused(g, "/studio/ up the tree", lambda b: b.get("/studio/%2e%2e/%2e%2e/etc/passwd"))
    refused(g, "Last-Event-ID 2^63", lambda b: b.get(
        "/api/runs/nope/events", headers={"Last-Event-ID": str(2**63)}))
    refused(g, "Last-Event-ID -1", lambda b: b.get(
        "/api/runs/nope/events", headers={"Last-Event-ID": "-1"}))
    refused(g, "Last-Event-ID of 5000 digits", lambda b: b.get(
        "/api/runs/nope/events", headers={"Last-Event-ID": "9" * 5000}))
    refused(g, "runs limit 10^10", lambda b: b.get("/api/runs?limit=10000000000"))
    refused(g, "recordings offset 2^70", lambda b: b.get(f"/api/recordings?offset={2**70}"))

    # motion files (issue 12's importers): sized against the memory budget, no 500
    g = "motion"
    bvh_budget = 256 * 2**20 // 64  # max_input_bytes / server.uploads.MOTION_TEXT_COST
    refused(g, "motion: BVH declaring 10^9 frames", loose("m.bvh", lambda b: _bvh(
        2, frames_declared=10**9), task="other", unit="cm"))
    refused(g, "motion: BVH over the text budget", loose("m.bvh", lambda b: _bvh(
        bvh_budget + 4096), task="other", unit="cm"))
    accepted(g, "motion: BVH at the text budget (a long capture)", loose(
        "m.bvh", lambda b: _bvh(bvh_budget - 4096), task="other", unit="cm"))
    refused(g, "motion: BVH nested 5000 joints deep", loose("m.bvh", lambda b: _deep_bvh(5000),
                                                            task="other", unit="cm"))
    refused(g, "motion: DeepMimic with a 5000-digit number", loose(
        "m.txt", b'{"Loop": "none", "Frames": [[' + b"9" * 5000 + b"]]}", task="other"))
    refused(g, "motion: DeepMimic nested 100000 deep", loose(
        "m.txt", b'{"Frames": ' + b"[" * 100_000 + b"]" * 100_000 + b"}", task="other"))
    refused(g, "motion: DeepMimic over the text budget", loose(
        "m.txt", lambda b: b'{"Frames": [' + b" " * (bvh_budget + 4096) + b"]}", task="other"))
    refused(g, "motion: NPY of positions declaring 10^9 frames", loose(
        "m.npy", _npy_declaring((10**9, 17, 3)), task="other", joint_map="coco17", fps="30"))
    refused(g, "motion: CSV of positions over the text budget", loose(
        "m.csv", lambda b: b"t,nose_x,nose_y,nose_z\n" + b"0,0,0,0\n" * (bvh_budget // 8 + 1),
        task="other", joint_map="coco17"))

    # loopback is not an open door
    g = "origin"
    refused(g, "a foreign Host (DNS rebinding) reading", lambda b: b.get(
        "/api/recordings", headers={"host": "evil.example:8000"}))
    refused(g, "a foreign Host deleting", lambda b: b.answer(b.http.delete(
        "/api/recordings/milk-00", headers={"host": "rebind.evil.example"})))
    refused(g, "a cross-site upload (Origin)", lambda b: b.answer(b.http.post(
        "/api/recordings", files=[("files", ("e.json", b"[0,1,0]"))], data={"task": "milk"},
        headers={"origin": "http://evil.example"})))
    refused(g, "a cross-site DELETE with Origin null", lambda b: b.answer(b.http.delete(
        "/api/runs/nope", headers={"origin": "null"})))
    refused(g, "a cross-site PUT (Sec-Fetch-Site)", lambda b: b.post(
        "/api/recordings/milk-00/labels", {"segments": []}, method="PUT",
        headers={"sec-fetch-site": "cross-site"}))
    refused(g, "a cross-site websocket to /studio", lambda b: _ws_handshake(
        *_host_port(b.base), "/studio", {"Host": _netloc(b.base), "Origin": "http://evil.ex"}))
    refused(g, "a foreign Host on /studio's websocket", lambda b: _ws_handshake(
        *_host_port(b.base), "/studio", {"Host": "evil.example"}))
    refused(g, "a cross-site websocket to viser's port", lambda b: _ws_handshake(
        "127.0.0.1", b.studio_port, "/", {"Host": f"127.0.0.1:{b.studio_port}",
                                           "Origin": "http://evil.example"}))
    refused(g, "a foreign Host on viser's websocket", lambda b: _ws_handshake(
        "127.0.0.1", b.studio_port, "/", {"Host": f"evil.example:{b.studio_port}"}))
    return out


def _bvh(size: int, frames_declared: int | None = None) -> bytes:
    """A BVH of a person standing (tests/server/motion_files.py) of about ``size`` bytes."""
    sys.path.insert(0, str(REPO))
    from tests.server.motion_files import standing_bvh

    one = standing_bvh(seconds=1.0)
    head, _, frames = one.partition("Frame Time:")
    line = frames.splitlines()[1] + "\n"
    n = max(2, (size - len(head) - 40) // len(line))
    text = (f"{head.replace('Frames: 30', f'Frames: {frames_declared or n}')}Frame Time: "
            f"0.008333\n{line * n}")
    return text.encode()


def _deep_bvh(depth: int) -> bytes:
    """A BVH whose joints nest ``depth`` deep."""
    opens = "".join(f"JOINT j{k}\n{{\nOFFSET 0 0 1\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
                    for k in range(depth))
    text = ("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition "
            "Zrotation Xrotation Yrotation\n" + opens + "}\n" * (depth + 1) +
            "MOTION\nFrames: 2\nFrame Time: 0.0333\n" +
            (" ".join(["0"] * (6 + 3 * depth)) + "\n") * 2)
    return text.encode()


def _npy_declaring(shape: tuple[int, ...]) -> bytes:
    """An NPY whose header declares ``shape`` float64 and holds 80 bytes."""
    import io as _io

    out = _io.BytesIO()
    np.lib.format.write_array_header_1_0(out, {"descr": "<f8", "fortran_order": False,
                                               "shape": shape})
    return out.getvalue() + b"\0" * 80


def big_inputs(tmp: Path) -> dict[str, Callable[[], bytes]]:
    """The inputs that take a while to make (bombs, videos), by name."""
    from hostile_inputs import mp4, npz_bomb, zip_stream_bomb

    videos = {f"mp4-{n}-{w}x{h}": (n, w, h) for n, w, h in [
        (300, 1920, 1080), (900, 1920, 1080), (5, 2560, 1440), (30, 320, 240)]}
    made: dict[str, Callable[[], bytes]] = {
        "npz-1gib": lambda: npz_bomb("t", (2**27,)),
        "npz-200mb-nan": lambda: npz_bomb("t", (25_000_000,), fill=b"\xff"),
        "zip-2gib": lambda: zip_stream_bomb("events.npz", b"\0", 2**31),
        "zip-csv-400mb": lambda: zip_stream_bomb("hand.csv", b"0,0,0\n", 400 * 2**20,
                                                 b"t,x,y\n"),
    }
    for name, (n, w, h) in videos.items():
        made[name] = lambda n=n, w=w, h=h, name=name: mp4(tmp / f"{name}.mp4", n, w, h)
    return made


def prepare(bench: Bench) -> None:
    """Make (or find in the cache) every big input before the cases are timed."""
    for name in big_inputs(bench.tmp):
        bench.input(name)


def _declared_length(b: Bench) -> Answer:
    """A multipart upload that declares 10^12 bytes and sends 100."""
    host, port = _host_port(b.base)
    head = (f"POST /api/recordings HTTP/1.1\r\nHost: {host}:{port}\r\n"
            "Content-Type: multipart/form-data; boundary=x\r\n"
            f"Content-Length: {10**12}\r\nConnection: close\r\n\r\n").encode()
    with socket.create_connection((host, port), timeout=15) as sock:
        sock.sendall(head + b"x" * 100)
        data = b""
        while chunk := sock.recv(65536):
            data += chunk
    status = int(data.split(b" ", 2)[1])
    return Answer(status, data.partition(b"\r\n\r\n")[2].decode("latin-1")[:200])


def _netloc(base: str) -> str:
    return base.removeprefix("http://")


def _host_port(base: str) -> tuple[str, int]:
    host, port = _netloc(base).split(":")
    return host, int(port)


# -- 200 event streams ---------------------------------------------------------------------------


async def _streams(base: str, run_id: str, n: int, extra: int, seconds: float, pid: int
                   ) -> tuple[list[float], int, int, int, float]:
    """Open ``n`` streams of a run; time /api/health while they are open and ``extra`` more
    streams are tried (past the server's limit they must get 429).

    Each stream is a plain asyncio connection that sends its GET and counts the bytes it
    receives: an HTTP client library would parse every chunk in Python and take, on this
    shared machine, the CPU the server's answer is timed with (200 real clients would be
    other browsers and other machines).

    Returns:
        health latencies [s], streams that opened, extra streams refused with 429, errors,
        the server's CPU while health was timed [cores].
    """
    host, port = _host_port(base)
    request = (f"GET /api/runs/{run_id}/events HTTP/1.1\r\nHost: {host}:{port}\r\n"
               "Accept: text/event-stream\r\n\r\n").encode()
    opened, refused, errors, answered = 0, 0, 0, 0
    received = [0]
    ready = asyncio.Event()
    extras_answered = asyncio.Event()
    stop = asyncio.Event()

    async def follow(count: bool) -> None:
        nonlocal opened, errors, refused, answered
        writer = None
        try:
            reader, writer = await asyncio.open_connection(host, port)
            writer.write(request)
            head = await asyncio.wait_for(reader.readuntil(b"\r\n\r\n"), timeout=60)
            status = int(head.split(b" ", 2)[1])
            if not count:
                answered += 1
                if answered == extra:
                    extras_answered.set()
                if status == 429:
                    refused += 1
                    return
            if status != 200:
                errors += 1
                return
            if count:
                opened += 1
                if opened == n:
                    ready.set()
            while not stop.is_set():
                chunk = await reader.read(65536)
                if not chunk:
                    return
                received[0] += len(chunk)
        except (OSError, asyncio.IncompleteReadError, asyncio.LimitOverrunError,
                TimeoutError, ValueError):
            errors += 1
        finally:
            if writer is not None:
                writer.close()

    tasks = [asyncio.create_task(follow(True)) for _ in range(n)]
    try:
        await asyncio.wait_for(ready.wait(), timeout=60)
    except TimeoutError:
        pass
    received[0] = 0
    t0, cpu0 = time.perf_counter(), _cpu_seconds(pid)
    timing = asyncio.create_task(asyncio.to_thread(_time_health_apart, base, seconds))
    tasks += [asyncio.create_task(follow(False)) for _ in range(extra)]
    latencies = await timing
    cpu = (_cpu_seconds(pid) - cpu0) / (time.perf_counter() - t0)
    print(f"  streams received {received[0] / (time.perf_counter() - t0) / 1e3:.0f} kB/s "
          "while /api/health was timed", file=sys.stderr)
    try:
        await asyncio.wait_for(extras_answered.wait(), timeout=30)
    except TimeoutError:
        pass
    stop.set()
    for task in tasks:
        task.cancel()
    await asyncio.gather(*tasks, return_exceptions=True)
    return latencies, opened, refused, errors, cpu


def _percentiles(latencies: list[float]) -> tuple[float, float]:
    if not latencies:
        return float("nan"), float("nan")
    return (float(np.percentile(latencies, 50) * 1000),
            float(np.percentile(latencies, 99) * 1000))


def _cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _wait_running(bench: Bench, run_id: str, timeout: float = 30.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if bench.http.get(f"/api/runs/{run_id}").json()["events"] > 0:
            return
        time.sleep(0.1)


def _time_health_apart(base: str, seconds: float) -> list[float]:
    """:func:`_time_health` in a process of its own (the streams' client loop is busy)."""
    out = subprocess.run([sys.executable, __file__, "--time-health", base, str(seconds)],
                         capture_output=True, text=True, check=True, timeout=seconds + 60)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _time_health(base: str, seconds: float) -> list[float]:
    out = []
    with httpx.Client(base_url=base, timeout=10) as client:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            t0 = time.perf_counter()
            client.get("/api/health")
            out.append(time.perf_counter() - t0)
            time.sleep(0.01)
    return out


# -- report --------------------------------------------------------------------------------------


def _table(results: list[Result]) -> None:
    print("rss MB: the peak memory growth of the server and its worker processes during the case "
          "(sum of PSS, sampled every 10 ms); server: the server process alone (its RSS peak, "
          "VmHWM after a reset)")
    print(f"{'group':<9} {'case':<52} {'expect':<8} {'status':>6} {'named':>5} {'rss MB':>7} "
          f"{'server':>7} {'s':>6}  left behind")
    for r in results:
        print(f"{r.case.group:<9} {r.case.name[:52]:<52} {r.case.expect:<8} "
              f"{r.answer.status:>6} {'yes' if r.named else 'NO':>5} {r.rss_mb:>7.1f} "
              f"{r.server_mb:>7.1f} {r.seconds:>6.2f}  {', '.join(r.left) or '-'}")
    bad = [r for r in results if r.answer.status >= 500 or r.bad_accepted or not r.named]
    for r in bad:
        print(f"!! {r.case.name}: {r.answer.status} {r.answer.detail[:200]}")


def main() -> None:
    if len(sys.argv) == 6 and sys.argv[1] == "--serve":
        _serve(int(sys.argv[2]), int(sys.argv[3]), Path(sys.argv[4]), Path(sys.argv[5]))
        return
    if len(sys.argv) == 4 and sys.argv[1] == "--time-health":
        print(json.dumps(_time_health(sys.argv[2], float(sys.argv[3]))))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="a shorter health window")
    ap.add_argument("--streams", type=int, default=200)
    ap.add_argument("--only", default=None, help="run the cases whose name has this text")
    args = ap.parse_args()
    load_before = os.getloadavg()[0]
    corpus = [c for c in cases() if args.only is None or args.only in c.name]
    with tempfile.TemporaryDirectory() as tmp:
        proc, base, data = _start(Path(tmp))
        try:
            bench = Bench(base, data, proc.pid, Path(tmp))
            bench.studio_port = int(urlparse_port(bench.http.get("/api/health").json()[
                "studio_url"]))
            bench.psm = bench.post("/api/models", {"kind": "psm", "action": "pour",
                                                   "recordings": ["milk-00", "milk-01"]}).created
            prepare(bench)  # the bombs are made before any case is timed
            bench.run_until_end({"experiment": "via-point", "config": {  # the first worker
                "series": 1, "learner": {"iterations": 3}}}, timeout=30)  # starts a resource
            # tracker process that stays: started here, it is not left behind by a case
            results = []
            for case in corpus:
                results.append(run_case(bench, case))
                r = results[-1]
                print(f"  {r.answer.status} {r.seconds:6.2f} s {r.rss_mb:7.1f} MB  "
                      f"{case.name}: {r.answer.detail[:90]}", file=sys.stderr, flush=True)
            window = 3.0 if args.quick else 10.0
            run = bench.post("/api/runs", {"experiment": "via-point", "config": {  # ended by
                "series": 1, "learner": {"iterations": 10000, "rollouts_per_iteration": 20}}})
            _wait_running(bench, run.created or "")
            cpu0 = _cpu_seconds(proc.pid)
            quiet = _time_health_apart(base, window)  # the peer: the same run, no stream
            cpu_quiet = (_cpu_seconds(proc.pid) - cpu0) / window
            health, opened, refused_429, stream_errors, cpu_streams = asyncio.run(_streams(
                base, run.created or "", args.streams, STREAM_LIMIT - args.streams + 3,
                window, proc.pid))
            still = bench.http.get(f"/api/runs/{run.created}").json()["status"]
            bench.http.delete(f"/api/runs/{run.created}")
            server_alive = proc.poll() is None
        finally:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=30)
    _table(results)
    p50, p99 = _percentiles(health)
    q50, q99 = _percentiles(quiet)
    print(f"/api/health while a run computes, no stream open: p50 {q50:.1f} ms, p99 {q99:.1f} "
          f"ms over {len(quiet)} calls (server CPU {cpu_quiet:.2f} cores)")
    print(f"{opened} event streams open on the same run: /api/health p50 {p50:.1f} ms, "
          f"p99 {p99:.1f} ms over {len(health)} calls (server CPU {cpu_streams:.2f} cores); "
          f"{refused_429} of "
          f"{STREAM_LIMIT - args.streams + 3} streams past them refused with 429 (the limit "
          f"is {STREAM_LIMIT}, the run was {still}); {stream_errors} stream errors; server "
          f"alive at the end: "
          f"{server_alive}; load average before: {load_before:.2f}")
    print(json.dumps({
        "bench": "hostile", "cases": len(results),
        "status_5xx": sum(r.answer.status >= 500 for r in results),
        "accepted_bad": sum(r.bad_accepted for r in results),
        "max_rss_growth_mb": round(max((r.rss_mb for r in results), default=0.0), 1),
        "max_server_rss_growth_mb": round(max((r.server_mb for r in results), default=0.0), 1),
        "max_case_s": round(max((r.seconds for r in results), default=0.0), 2),
        "left_behind": sum(bool(r.left) for r in results),
        "health_p99_ms_under_200_streams": round(p99, 1),
        "health_p50_ms_under_200_streams": round(p50, 1),
        "health_p99_ms_no_stream": round(q99, 1), "health_p50_ms_no_stream": round(q50, 1),
        "load_before": round(load_before, 2),
        "unnamed_refusals": sum(not r.named for r in results),
        "streams_opened": opened, "streams_refused_429": refused_429,
        "stream_errors": stream_errors, "server_alive": server_alive,
        "refused": sum(r.case.expect == "refused" for r in results),
        "accepted": sum(r.case.expect == "accepted" for r in results),
        "worst_rss_case": max(results, key=lambda r: r.rss_mb).case.name if results else "",
        "slowest_case": max(results, key=lambda r: r.seconds).case.name if results else "",
    }))


def urlparse_port(url: str) -> int:
    from urllib.parse import urlsplit

    return int(urlsplit(url).port or 80)


if __name__ == "__main__":
    main()
