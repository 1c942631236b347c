"""Run budgets on a real server: a run past its wall clock, memory or events ends failed with
the reason and frees its slot for the next; a config asking too many rollouts is never queued."""

from __future__ import annotations

import time

import httpx
import pytest

from core.experiments.registry import EXPERIMENTS
from server.app import create_app
from server.runs.budget import ROLLOUTS, RunBudget, check_rollouts, rollouts_of
from tests.server.fake_experiments import COUNT
from tests.server.live_server import live_server


def _wait(base: str, run_id: str, timeout: float = 60.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        run = httpx.get(f"{base}/api/runs/{run_id}").json()
        if run["status"] not in ("queued", "running"):
            return run
        time.sleep(0.1)
    raise AssertionError(f"run {run_id} did not end in {timeout} s")


def _start(base: str, **config) -> str:
    r = httpx.post(f"{base}/api/runs", json={"experiment": "count", "config": config})
    assert r.status_code == 202, r.text
    return r.json()["id"]


WALL_S = 20.0  # [s] from launch: a worker's start takes seconds on a loaded machine


def _server(settings, embedded, **budgets):
    return live_server(create_app(
        settings.replace(studio=False, recordings_dir=embedded, max_concurrent_runs=1,
                         **budgets), experiments={**EXPERIMENTS, "count": COUNT}))


@pytest.fixture
def one_slot(settings, embedded):
    """A server with one worker slot and small memory and event budgets."""
    with _server(settings, embedded, run_memory_bytes=256 * 2**20, run_max_events=20) as base:
        yield base


@pytest.mark.slow
def test_a_run_past_its_wall_clock_ends_failed_and_the_next_starts(settings, embedded) -> None:
    with _server(settings, embedded, run_wall_s=WALL_S) as base:
        slow = _start(base, steps=300, delay_s=1.0)  # 300 s of work
        after = _start(base, steps=3)
        t0 = time.monotonic()
        run = _wait(base, slow)
        assert run["status"] == "failed"
        assert run["error"] == "the run went over its wall-clock budget of 20 s (run_wall_s)"
        assert WALL_S - 1 < run["finished_at"] - run["started_at"] < WALL_S + 3
        assert time.monotonic() - t0 < WALL_S + 10
        done = _wait(base, after)
        assert done["status"] == "done", done["error"]
        assert done["result"]["values"] == [0.0, 1.0, 2.0 ** 0.5]


def test_a_run_past_its_memory_budget_ends_failed_and_the_next_starts(one_slot: str) -> None:
    greedy = _start(one_slot, steps=3, allocate_mb=1024)  # 1 GiB against a 256 MiB budget
    after = _start(one_slot, steps=2)
    run = _wait(one_slot, greedy)
    assert run["status"] == "failed"
    assert run["error"].startswith("MemoryError: the run went over its memory budget")
    assert "256 MiB" in run["error"] and "run_memory_bytes" in run["error"]
    assert _wait(one_slot, after)["status"] == "done"


def test_a_run_that_fits_its_memory_budget_is_not_stopped(one_slot: str) -> None:
    assert _wait(one_slot, _start(one_slot, steps=2, allocate_mb=64))["status"] == "done"


def test_a_run_past_its_event_cap_ends_failed_keeping_the_events_it_may(one_slot: str) -> None:
    chatty = _start(one_slot, steps=100_000, delay_s=0.0)
    run = _wait(one_slot, chatty)
    assert run["status"] == "failed"
    assert run["error"] == "the run sent more than 20 progress events (run_max_events)"
    assert run["events"] == 20
    assert _wait(one_slot, _start(one_slot, steps=2))["status"] == "done"


def test_a_config_asking_too_many_rollouts_is_refused_before_queueing(one_slot: str) -> None:
    before = httpx.get(f"{one_slot}/api/runs").json()
    r = httpx.post(f"{one_slot}/api/runs", json={"experiment": "via-point", "config": {
        "series": 100, "learner": {"iterations": 10_000, "rollouts_per_iteration": 1000}}})
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert "2002000200 rollouts" in detail and "run_max_rollouts" in detail
    assert "series 100 x methods 2" in detail
    assert httpx.get(f"{one_slot}/api/runs").json() == before


def test_every_rollout_count_covers_what_the_default_config_runs() -> None:
    from core.config import config_to_dict
    from core.experiments.registry import load_experiment

    for name in ROLLOUTS:
        cfg = config_to_dict(load_experiment(name).config_type())
        count, words = rollouts_of(name, cfg)
        assert 0 < count <= RunBudget().max_rollouts, (name, count)  # defaults always run
        assert str(count) not in words  # the product in words, its factors only
    with pytest.raises(Exception, match="rollouts"):
        check_rollouts("liquid", {"trials": 100, "learner": {"iterations": 1000}},
                       RunBudget(max_rollouts=1000))


def test_the_via_point_count_is_an_upper_bound_of_a_real_run(client) -> None:
    config = {"series": 1, "learner": {"iterations": 4, "rollouts_per_iteration": 3}}
    r = client.post("/api/runs", json={"experiment": "via-point", "config": config})
    assert r.status_code == 202
    run_id = r.json()["id"]
    deadline = time.monotonic() + 120
    while (run := client.get(f"/api/runs/{run_id}").json())["status"] in ("queued", "running"):
        assert time.monotonic() < deadline
        time.sleep(0.2)
    assert run["status"] == "done", run["error"]
    ran = sum(c["rollouts"][0][-1] for c in run["result"]["curves"])
    count, _ = rollouts_of("via-point", run["config"])
    assert ran <= count <= 2 * ran + 2, (ran, count)
