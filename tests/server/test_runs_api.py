from __future__ import annotations

import json
import time

import pytest
from fastapi.testclient import TestClient

from core.experiments.registry import EXPERIMENTS
from server.app import create_app
from tests.server.fake_experiments import COUNT


def _wait_status(client: TestClient, run_id: str, statuses: tuple[str, ...],
                 timeout: float = 60.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        run = client.get(f"/api/runs/{run_id}").json()
        if run["status"] in statuses:
            return run
        time.sleep(0.1)
    raise AssertionError(f"run {run_id} still {run['status']} after {timeout} s")


def _sse(client: TestClient, run_id: str, headers: dict | None = None) -> list[dict]:
    events, current = [], {}
    with client.stream("GET", f"/api/runs/{run_id}/events", headers=headers or {}) as r:
        assert r.status_code == 200
        assert r.headers["content-type"].startswith("text/event-stream")
        for line in r.iter_lines():
            if not line:
                if current:
                    events.append(current)
                current = {}
                continue
            key, _, value = line.partition(":")
            current[key] = value.strip()
    return [{**e, "data": json.loads(e["data"])} for e in events if "data" in e]


def test_a_run_streams_ordered_progress_then_a_final_event(client: TestClient) -> None:
    r = client.post("/api/runs", json={"experiment": "count",
                                       "config": {"steps": 6, "delay_s": 0.05, "seed": 2}})
    assert r.status_code == 202
    run_id = r.json()["id"]
    events = _sse(client, run_id)
    progress = [e for e in events if e["event"] == "progress"]
    assert [e["data"]["step"] for e in progress] == list(range(6))
    assert [int(e["id"]) for e in progress] == list(range(1, 7))
    assert events[-1]["event"] == "end" and events[-1]["data"]["status"] == "done"
    run = client.get(f"/api/runs/{run_id}").json()
    assert run["status"] == "done" and run["events"] == 6
    assert run["result"]["values"] == [float(200 + s) ** 0.5 for s in range(6)]
    # Resuming after event 4 replays only 5 and 6.
    tail = _sse(client, run_id, headers={"Last-Event-ID": "4"})
    assert [e["id"] for e in tail if e["event"] == "progress"] == ["5", "6"]


def test_a_failing_run_is_marked_failed_and_the_server_keeps_serving(client) -> None:
    run_id = client.post("/api/runs", json={"experiment": "count",
                                            "config": {"fail_at": 2}}).json()["id"]
    run = _wait_status(client, run_id, ("failed",))
    assert "planted failure at step 2" in run["error"] and run["events"] == 2
    assert client.get("/api/health").json()["status"] == "ok"


def test_a_worker_that_dies_marks_its_run_failed(client: TestClient) -> None:
    run_id = client.post("/api/runs", json={"experiment": "count",
                                            "config": {"crash_at": 1}}).json()["id"]
    run = _wait_status(client, run_id, ("failed",))
    assert "died" in run["error"] and "-9" in run["error"]
    ok = client.post("/api/runs", json={"experiment": "count", "config": {"steps": 1}})
    assert _wait_status(client, ok.json()["id"], ("done",))["status"] == "done"


def test_cancel_stops_a_running_run(client: TestClient) -> None:
    run_id = client.post("/api/runs", json={"experiment": "count",
                                            "config": {"steps": 1000, "delay_s": 0.05}}
                         ).json()["id"]
    _wait_status(client, run_id, ("running",))
    time.sleep(0.5)
    r = client.delete(f"/api/runs/{run_id}")
    assert r.json()["status"] == "cancelled"
    n = client.get(f"/api/runs/{run_id}").json()["events"]
    time.sleep(0.5)
    assert client.get(f"/api/runs/{run_id}").json()["events"] == n  # nothing after cancel
    events = _sse(client, run_id)
    assert events[-1]["data"]["status"] == "cancelled"


def test_runs_beyond_the_limit_queue(settings, embedded) -> None:
    app = create_app(settings.replace(studio=False, max_concurrent_runs=1, max_queued_runs=1),
                     experiments={**EXPERIMENTS, "count": COUNT})
    with TestClient(app) as client:
        slow = {"experiment": "count", "config": {"steps": 200, "delay_s": 0.05}}
        first = client.post("/api/runs", json=slow).json()["id"]
        _wait_status(client, first, ("running",))
        second = client.post("/api/runs", json=slow).json()["id"]
        assert client.get(f"/api/runs/{second}").json()["status"] == "queued"
        third = client.post("/api/runs", json=slow)
        assert third.status_code == 429 and "max_queued_runs" in third.json()["detail"]
        client.delete(f"/api/runs/{first}")
        _wait_status(client, second, ("running",))
        client.delete(f"/api/runs/{second}")


@pytest.mark.parametrize(("body", "reason"), [
    ({"experiment": "juggling"}, "juggling"),
    ({"experiment": "count", "config": {"stepz": 3}}, "stepz"),
    ({"experiment": "count", "config": {"steps": "many"}}, "many"),
])
def test_bad_run_requests_are_422(client: TestClient, body, reason) -> None:
    r = client.post("/api/runs", json=body)
    assert r.status_code == 422 and reason in json.dumps(r.json())
    assert client.get("/api/runs").json() == []


def test_unknown_run_is_404(client: TestClient) -> None:
    assert client.get("/api/runs/nope").status_code == 404
    assert client.get("/api/runs/nope/events").status_code == 404
    assert client.delete("/api/runs/nope").status_code == 404


def test_a_real_via_point_run_completes(client: TestClient) -> None:
    config = {"series": 1, "learner": {"iterations": 3, "rollouts_per_iteration": 4, "n_best": 4}}
    run_id = client.post("/api/runs", json={"experiment": "via-point", "config": config}
                         ).json()["id"]
    events = _sse(client, run_id)
    assert events[-1]["data"]["status"] == "done", events[-1]
    progress = [e["data"] for e in events if e["event"] == "progress"]
    assert progress and all("cost_mean" in p for p in progress)
    result = client.get(f"/api/runs/{run_id}").json()["result"]
    assert result is not None and json.dumps(result)


def test_unfinished_runs_are_interrupted_after_a_restart(settings, embedded) -> None:
    app = create_app(settings.replace(studio=False), experiments={**EXPERIMENTS, "count": COUNT})
    with TestClient(app) as client:
        run_id = client.post("/api/runs", json={"experiment": "count",
                                                "config": {"steps": 500, "delay_s": 0.05}}
                             ).json()["id"]
        _wait_status(client, run_id, ("running",))
    with TestClient(create_app(settings.replace(studio=False))) as client:
        run = client.get(f"/api/runs/{run_id}").json()
        assert run["status"] == "interrupted"
