"""The Ray executor on a local Ray cluster started here: same results as local, runs, faults.

Ray is in the ``ray`` extra, which ``make test`` installs: without it these tests fail (no skip).
"""

from __future__ import annotations

import json
import shutil
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import ray

from core.config import make_config
from core.errors import ApprenticeError, InvalidParameter
from core.experiments.liquid import LiquidConfig, run_liquid
from core.experiments.registry import EXPERIMENTS
from core.experiments.via_point import ViaPointConfig, run_via_point
from core.jsonsafe import jsonable
from server.cli import main
from server.config import Settings
from server.runs import JobRunner, RunUpdate
from server.runs.ray_backend import check_address, ray_map
from server.store import RunRow, Store
from tests.server.fake_experiments import COUNT

SMALL = {"series": 2, "learner.iterations": 8, "learner.rollouts_per_iteration": 4,
         "learner.n_best": 4, "seed": 3}
CURVE_FIELDS = ("policy_cost", "trial_cost", "best_cost", "phase", "rollouts", "initial_cost",
                "via_distance", "final_theta")


@pytest.fixture(scope="module")
def cluster():
    temp = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # short: Ray's socket paths must fit
    ray.init(address="local", num_cpus=2, include_dashboard=False, _temp_dir=temp,
             log_to_driver=False)
    yield
    ray.shutdown()
    shutil.rmtree(temp, ignore_errors=True)


@pytest.fixture
def runner(cluster, tmp_path: Path):
    store = Store(tmp_path / "runs.sqlite3")
    jobs = JobRunner(store, max_concurrent=2, executor="ray",
                     experiments={**EXPERIMENTS, "count": COUNT})
    jobs.start()
    yield jobs
    jobs.stop()
    store.close()


def _wait(runner: JobRunner, run_id: str, statuses: tuple[str, ...],
          timeout: float = 30.0) -> RunRow:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        run = runner.store.get_run(run_id)
        if run.status in statuses:
            return run
        time.sleep(0.05)
    raise AssertionError(f"run {run_id} still {run.status} after {timeout} s")


def test_ray_map_gives_the_local_results_and_progress_for_the_same_seeds(cluster) -> None:
    config = make_config(ViaPointConfig, SMALL)
    local_rows: list = []
    ray_rows: list = []
    local = run_via_point(config, on_progress=lambda s, m: local_rows.append((s, m)))
    remote = run_via_point(config, on_progress=lambda s, m: ray_rows.append((s, m)),
                           map_series=ray_map)
    for a, b in zip(local.curves, remote.curves, strict=True):
        assert a.method == b.method
        for name in CURVE_FIELDS:
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(local.q_after, remote.q_after)
    assert ray_rows == local_rows
    assert [s for s, _ in ray_rows] == list(range(1, 2 * 2 * 8 + 1))


def test_liquid_trials_on_ray_equal_the_local_ones(cluster) -> None:
    config = make_config(LiquidConfig, {"trials": 2, "learner.iterations": 3, "profile_every": 3})
    local_rows: list = []
    ray_rows: list = []
    local = run_liquid(config, on_progress=lambda s, m: local_rows.append((s, m)))
    remote = run_liquid(config, on_progress=lambda s, m: ray_rows.append((s, m)),
                        map_series=ray_map)
    for name in ("final_theta", "cost", "best_cost", "duration", "spilled", "profiles",
                 "final_duration", "final_cost", "rollouts"):
        np.testing.assert_array_equal(getattr(local, name), getattr(remote, name))
    assert ray_rows == local_rows and len(ray_rows) == 2 * 3


def test_a_via_point_run_on_ray_completes_in_order_with_the_local_result(runner) -> None:
    updates: list[RunUpdate] = []
    lock = threading.Lock()

    def listen(update: RunUpdate) -> None:
        with lock:
            updates.append(update)

    runner.subscribe(listen)
    run = runner.submit("via-point", SMALL)
    done = _wait(runner, run.id, ("done", "failed"))
    assert done.status == "done", done.error
    steps = [u.event.step for u in updates if u.kind == "progress" and u.run_id == run.id]
    assert steps == list(range(1, 2 * 2 * 8 + 1))
    assert [e.step for e in runner.store.run_events(run.id)] == steps
    local = jsonable(run_via_point(make_config(ViaPointConfig, SMALL)).to_dict())
    assert done.result["curves"] == local["curves"]
    assert done.result["summary"] == local["summary"]


def test_a_task_that_raises_marks_its_run_failed(runner) -> None:
    run = runner.submit("count", {"fail_at": 2})
    failed = _wait(runner, run.id, ("done", "failed"))
    assert failed.status == "failed"
    assert "planted failure at step 2" in failed.error
    assert len(runner.store.run_events(run.id)) == 2


def test_a_task_whose_worker_dies_marks_its_run_failed_and_later_runs_work(runner) -> None:
    run = runner.submit("count", {"crash_at": 1, "delay_s": 0.01})
    failed = _wait(runner, run.id, ("done", "failed"))
    assert failed.status == "failed" and "died" in failed.error, failed.error
    ok = runner.submit("count", {"steps": 2})
    assert _wait(runner, ok.id, ("done", "failed")).status == "done"


def test_cancel_kills_the_ray_task(runner) -> None:
    run = runner.submit("count", {"steps": 1000, "delay_s": 0.05})
    _wait(runner, run.id, ("running",))
    deadline = time.monotonic() + 20
    while not runner.store.run_events(run.id) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert runner.cancel(run.id).status == "cancelled"
    deadline = time.monotonic() + 20
    while ray.available_resources().get("CPU", 0) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    assert ray.available_resources().get("CPU", 0) == 2  # the task's worker let go of its CPU
    n = len(runner.store.run_events(run.id))
    time.sleep(0.5)
    assert len(runner.store.run_events(run.id)) == n
    assert runner.store.get_run(run.id).status == "cancelled"


def test_cancel_kills_the_series_tasks_of_a_run_too(runner) -> None:
    long = {"series": 4, "learner": {"iterations": 3000, "rollouts_per_iteration": 4, "n_best": 4}}
    run = runner.submit("via-point", long)  # 8 series of several seconds each
    _wait(runner, run.id, ("running",))
    time.sleep(3.0)  # the series tasks are running now
    assert ray.available_resources().get("CPU", 0) < 2
    runner.cancel(run.id)
    deadline = time.monotonic() + 5
    while ray.available_resources().get("CPU", 0) < 2 and time.monotonic() < deadline:
        time.sleep(0.1)
    assert ray.available_resources().get("CPU", 0) == 2
    assert runner.store.get_run(run.id).status == "cancelled"


def test_the_cli_runs_via_point_series_on_ray(cluster, tmp_path: Path) -> None:
    sets = [arg for k, v in SMALL.items() for arg in ("--set", f"{k}={v}")]
    assert main(["experiment", "via-point", "--executor", "ray", *sets,
                 "--out", str(tmp_path)]) == 0
    result = json.loads((tmp_path / "result.json").read_text())
    local = json.loads(json.dumps(run_via_point(make_config(ViaPointConfig, SMALL)).to_dict()))
    assert result["curves"] == local["curves"]


def test_the_cli_refuses_ray_for_an_experiment_without_series(tmp_path: Path, capsys) -> None:
    assert main(["experiment", "kitchen", "--executor", "ray", "--out", str(tmp_path)]) == 2
    assert "no learning series" in capsys.readouterr().err


@pytest.mark.parametrize("address", ["auto", "10.0.0.5:6379", "head.local:6379", None])
def test_ray_addresses_accepted(address) -> None:
    assert check_address(address) == address


@pytest.mark.parametrize("address", ["", "10.0.0.5", "http://x:1", "a b:1"])
def test_bad_ray_addresses_are_refused(address) -> None:
    with pytest.raises(InvalidParameter, match="ray_address"):
        check_address(address)


def test_a_ray_address_needs_the_ray_executor(tmp_path: Path) -> None:
    with pytest.raises(InvalidParameter, match="executor='ray'"):
        Settings(ray_address="auto", data_dir=tmp_path)
    assert Settings(executor="ray", ray_address="auto", data_dir=tmp_path).ray_address == "auto"
    with pytest.raises(ApprenticeError, match="executor='ray'"):
        JobRunner(Store(tmp_path / "x.sqlite3"), ray_address="auto")
