"""Event streams on a real server: a bound on open streams (429), every event to every stream in
order from one broadcaster, history beyond the window read in pages, no store read on the loop."""

from __future__ import annotations

import json
import threading
import time

import httpx
import pytest

from core.experiments.registry import EXPERIMENTS
from server.app import create_app
from server.services import run_streams
from server.store import Store
from tests.server.fake_experiments import COUNT
from tests.server.live_server import live_server


def _events(base: str, run_id: str, last: int | None = None) -> list[dict]:
    headers = {} if last is None else {"Last-Event-ID": str(last)}
    out, current = [], {}
    with httpx.stream("GET", f"{base}/api/runs/{run_id}/events", headers=headers,
                      timeout=60) as r:
        assert r.status_code == 200, r.read()
        for line in r.iter_lines():
            if not line:
                if "data" in current:
                    out.append({**current, "data": json.loads(current["data"])})
                current = {}
                continue
            key, _, value = line.partition(":")
            current[key] = value.strip()
    return out


def _run(base: str, **config) -> str:
    r = httpx.post(f"{base}/api/runs", json={"experiment": "count", "config": config})
    assert r.status_code == 202, r.text
    return r.json()["id"]


@pytest.fixture
def served(settings, embedded):
    app = create_app(settings.replace(studio=False, recordings_dir=embedded, max_open_streams=3),
                     experiments={**EXPERIMENTS, "count": COUNT})
    with live_server(app) as base:
        yield app, base


def test_streams_past_the_limit_get_429_and_a_closed_one_frees_its_slot(served) -> None:
    app, base = served
    run_id = _run(base, steps=2000, delay_s=0.05)
    opened: list[httpx.Response] = []
    with httpx.Client(base_url=base, timeout=30) as client:
        for _ in range(3):
            r = client.send(client.build_request("GET", f"/api/runs/{run_id}/events"),
                            stream=True)
            assert r.status_code == 200
            opened.append(r)
        refused = client.get(f"/api/runs/{run_id}/events")
        assert refused.status_code == 429
        assert refused.json()["detail"] == (
            f"3 event streams are open (max_open_streams=3); close one, or poll "
            f"GET /api/runs/{run_id}")
        opened.pop().close()
        deadline = time.monotonic() + 10
        while app.state.run_streams.open_count > 2:
            assert time.monotonic() < deadline, "a closed stream kept its slot"
            time.sleep(0.05)
        again = client.send(client.build_request("GET", f"/api/runs/{run_id}/events"),
                            stream=True)
        assert again.status_code == 200
        again.close()
        for r in opened:
            r.close()
    httpx.delete(f"{base}/api/runs/{run_id}")


def test_every_stream_of_a_run_gets_every_event_in_order(settings, embedded) -> None:
    app = create_app(settings.replace(studio=False, recordings_dir=embedded),
                     experiments={**EXPERIMENTS, "count": COUNT})
    with live_server(app) as base:
        run_id = _run(base, steps=40, delay_s=0.02)
        got: list[list[dict]] = []
        threads = [threading.Thread(target=lambda: got.append(_events(base, run_id)))
                   for _ in range(12)]
        for t in threads:
            t.start()
        for t in threads:
            t.join(timeout=120)
        assert len(got) == 12
        for events in got:
            progress = [e for e in events if e["event"] == "progress"]
            assert [int(e["id"]) for e in progress] == list(range(1, 41))
            assert [e["data"]["step"] for e in progress] == list(range(40))
            assert events[-1]["event"] == "end" and events[-1]["data"] == {
                "status": "done", "error": None, "events": 40}
        assert app.state.run_streams.open_count == 0
        assert app.state.run_streams._runs == {}  # the broadcaster left with its last stream


def test_history_beyond_the_window_is_read_in_pages(settings, embedded, monkeypatch) -> None:
    monkeypatch.setattr(run_streams, "WINDOW", 4)
    monkeypatch.setattr(run_streams, "PAGE", 3)
    app = create_app(settings.replace(studio=False, recordings_dir=embedded),
                     experiments={**EXPERIMENTS, "count": COUNT})
    with live_server(app) as base:
        run_id = _run(base, steps=25)
        everything = _events(base, run_id)  # after the end: 25 events, a window of 4
        assert [int(e["id"]) for e in everything if e["event"] == "progress"] == list(
            range(1, 26))
        tail = _events(base, run_id, last=7)
        assert [int(e["id"]) for e in tail if e["event"] == "progress"] == list(range(8, 26))
        assert _events(base, run_id, last=25)[-1]["data"]["events"] == 25


def test_streams_never_read_the_store_on_the_event_loop(settings, embedded, monkeypatch
                                                         ) -> None:
    reads: list[str] = []
    real = Store._query

    def query(self, sql, args=()):
        reads.append(threading.current_thread().name)
        return real(self, sql, args)

    monkeypatch.setattr(Store, "_query", query)
    app = create_app(settings.replace(studio=False, recordings_dir=embedded),
                     experiments={**EXPERIMENTS, "count": COUNT})
    with live_server(app) as base:  # uvicorn's loop runs in the thread "live-uvicorn"
        run_id = _run(base, steps=30, delay_s=0.01)
        reads.clear()
        for last in (None, 10):
            assert _events(base, run_id, last)[-1]["event"] == "end"
    assert reads, "the streams read nothing from the store"
    assert "live-uvicorn" not in reads


def test_a_batch_wakes_streams_a_group_per_turn_of_the_loop() -> None:
    """Between two groups of woken streams the loop turns (and reads other requests)."""
    import asyncio

    async def main() -> list[int]:
        b = run_streams._Broadcaster("r", asyncio.get_running_loop())
        waiters = [b.changed() for _ in range(2 * run_streams.WAKE_GROUP + 5)]
        b._wake()
        done = [sum(w.done() for w in waiters)]
        for _ in range(3):
            await asyncio.sleep(0)
            done.append(sum(w.done() for w in waiters))
        return done

    g = run_streams.WAKE_GROUP
    assert asyncio.run(main()) == [g, 2 * g, 2 * g + 5, 2 * g + 5]
