"""Teach it over REST: a person's own upload becomes a learning run's demonstration."""

from __future__ import annotations

import io
import re

import numpy as np
import pytest
from fastapi.testclient import TestClient

from tests.experiments.recordings import carry_path, min_jerk
from tests.server.conftest import files_on_disk
from tests.server.motion_files import standing_bvh
from tests.server.test_runs_api import _sse

SMALL_HUMANOID = {"learner": {"iterations": 2, "rollouts": 2, "n_best": 2}}
SMALL_LIQUID = {"trials": 1, "seed": 2, "learner": {"iterations": 3},
                "plant": {"path_steps": 1000}, "costs": {"cost_steps": 50, "settle_steps": 10}}
SMALL_VIA_POINT = {"series": 1, "seed": 3, "learner": {"iterations": 3},
                   "costs": {"via_point": [0.55, 0.45], "via_time": 0.6}}


def _hand_path_csv(t: np.ndarray, p: np.ndarray) -> bytes:
    """A hand path as a person uploads one: a CSV, ``t`` [s] then x, y, z [m] per row."""
    rows = ["t,x,y,z"] + [",".join(f"{v:.6f}" for v in (ti, *pi))
                          for ti, pi in zip(t, p, strict=True)]
    return ("\n".join(rows) + "\n").encode()


def _upload_hand_path(client: TestClient, t: np.ndarray, p: np.ndarray, task: str,
                      fps: float = 30.0) -> dict:
    r = client.post("/api/recordings", files={"files": ("hand.csv", _hand_path_csv(t, p))},
                    data={"task": task, "fps": str(fps)})
    assert r.status_code == 201, r.text
    assert "trajectory.npz" in r.json()["files"]
    return r.json()


@pytest.mark.slow
def test_an_uploaded_bvh_drives_a_humanoid_run_to_done(client: TestClient) -> None:
    r = client.post("/api/recordings", files={"files": ("stand.bvh",
                                                        io.BytesIO(standing_bvh().encode()))},
                    data={"task": "other", "unit": "cm", "up_axis": "y"})
    assert r.status_code == 201, r.text
    rid = r.json()["id"]
    assert "skeleton.npz" in r.json()["files"]
    frames = r.json()["frames"]
    run = client.post("/api/runs", json={"experiment": "humanoid", "config": {
        **SMALL_HUMANOID, "demonstration": {"recording": rid, "start": 0, "end": frames}}})
    assert run.status_code == 202, run.text
    events = _sse(client, run.json()["id"])
    assert events[-1]["data"]["status"] == "done", events[-1]
    result = client.get(f"/api/runs/{run.json()['id']}").json()["result"]
    motions = result["motions"]
    assert len(motions) == 1 and rid in motions[0]["source"]
    assert motions[0]["rollouts"] > 2 and motions[0]["stance"]["demonstrator"][0] > 0.2


def test_a_humanoid_run_on_a_recording_without_a_skeleton_is_a_422(client: TestClient) -> None:
    r = client.post("/api/runs", json={"experiment": "humanoid", "config": {
        "demonstration": {"recording": "milk-00"}}})
    assert r.status_code == 422 and "skeleton" in r.json()["detail"]
    missing = client.post("/api/runs", json={"experiment": "humanoid", "config": {
        "demonstration": {"recording": "nope"}}})
    assert missing.status_code == 404
    assert client.get("/api/runs").json() == []


@pytest.mark.slow
def test_an_uploaded_hand_path_drives_a_liquid_run_to_done(client: TestClient) -> None:
    t, p = carry_path(duration=4.0, rest=0.4, rate=120.0)
    rec = _upload_hand_path(client, t, p, "liquid")
    # the segment starts a second in (frame 30 at 30 fps), 0.6 s into the carry: the rest
    # and the carry's first 0.6 s are not part of the demonstration
    start, end = 30, rec["frames"]
    run = client.post("/api/runs", json={"experiment": "liquid", "config": {
        **SMALL_LIQUID, "demonstration": {"recording": rec["id"], "start": start, "end": end}}})
    assert run.status_code == 202, run.text
    events = _sse(client, run.json()["id"])
    assert events[-1]["data"]["status"] == "done", events[-1]
    result = client.get(f"/api/runs/{run.json()['id']}").json()["result"]
    demo = result["demonstration"]
    assert demo["source"] == "recording" and demo["recording"] == rec["id"]
    # the path's samples are the segment's: none before its first frame, none after its end
    assert t[demo["first_sample"]] >= start / 30.0 - 1e-9
    assert t[demo["last_sample"]] <= (end - 1) / 30.0 + 1e-9
    # the demonstration lasts what the person's motion lasted inside the segment (the still
    # end cut): the carry from 1.0 s to its end at 4.4 s, less its last creeping millimetres
    assert 3.0 < demo["duration_s"] < 3.4 + 1e-9
    assert result["initial_duration"] == pytest.approx(demo["duration_s"], rel=0.005)


def test_an_unreachable_hand_path_is_a_422_naming_its_first_unreachable_point(
        client: TestClient, embedded) -> None:
    t = np.arange(0.0, 4.0, 0.01)
    s = min_jerk(t / 4.0)
    hand = np.stack([0.2 + 0.8 * s, 0.5 + 0.0 * s, 1.0 + 0.0 * s], axis=1)  # 0.8 m along x
    rec = _upload_hand_path(client, t, hand, "liquid", fps=100.0)
    before = files_on_disk(embedded)
    runs = client.get("/api/runs").json()
    r = client.post("/api/runs", json={"experiment": "liquid", "config": {
        **SMALL_LIQUID, "hand_path": {"scale": 1.0},  # kept at full size: beyond the arm
        "demonstration": {"recording": rec["id"]}}})
    assert r.status_code == 422, r.text
    msg = r.json()["detail"]
    assert rec["id"] in msg and "cannot carry the cup upright" in msg
    k = int(re.search(r"sample (\d+)", msg).group(1))
    assert float(re.search(r"t = ([0-9.]+) s", msg).group(1)) == pytest.approx(t[k], abs=1e-3)
    assert f"({hand[k, 0]:.3f}, {hand[k, 1]:.3f}, {hand[k, 2]:.3f})" in msg
    # the first unreachable point: placed on the tray and moved by x - x_0, it is out of reach;
    # the hand 3 cm before it is not (the IK, solved alone, independent of the check's path)
    from core.experiments.liquid import TASK_VIA_POINTS
    from core.sim.cup_arm import CupArm
    arm, tray = CupArm(), np.asarray(TASK_VIA_POINTS[0])
    for back, reachable in ((0.03, True), (0.0, False)):
        point = tray + hand[k] - hand[0] - [back, 0.0, 0.0]
        res = arm.ik(point[None], iterations=400, damping=1e-8, tol=1e-16)
        assert (res.position_error[0] < 1e-5) == reachable, (back, res.position_error[0])
    assert client.get("/api/runs").json() == runs  # nothing queued, nothing written
    assert files_on_disk(embedded) == before
    # fitted into the reach by the rule (scale 0), the same path is accepted
    ok = client.post("/api/runs", json={"experiment": "liquid", "config": {
        **SMALL_LIQUID, "learner": {"iterations": 1}, "demonstration": {"recording": rec["id"]}}})
    assert ok.status_code == 202, ok.text
    assert client.delete(f"/api/runs/{ok.json()['id']}").status_code == 200


def test_a_hand_path_without_three_dimensions_is_a_422(client: TestClient) -> None:
    t = np.arange(0.0, 3.0, 0.01)
    table = "t,x,y\n" + "\n".join(f"{a:.2f},{a:.2f},{a:.2f}" for a in t)  # x, y: no z
    r = client.post("/api/recordings", data={"task": "liquid"},
                    files={"files": ("flat.csv", table.encode())})
    assert r.status_code == 201, r.text
    run = client.post("/api/runs", json={"experiment": "liquid", "config": {
        "demonstration": {"recording": r.json()["id"]}}})
    assert run.status_code == 422 and "3-D hand path" in run.json()["detail"]


@pytest.mark.slow
def test_an_uploaded_hand_path_drives_a_via_point_run_to_done(client: TestClient) -> None:
    duration = 1.2
    t = np.arange(0.0, duration + 1e-9, 0.01)
    phi = np.pi * (0.1 + 0.6 * min_jerk(t / duration))
    sweep = np.stack([2.0 + 0.3 * np.cos(phi), -1.0 + 0.3 * np.sin(phi), 0.8 + 0 * t], 1)
    rec = _upload_hand_path(client, t, sweep, "via_point", fps=100.0)
    run = client.post("/api/runs", json={"experiment": "via-point", "config": {
        **SMALL_VIA_POINT, "demonstration": {"recording": rec["id"]}}})
    assert run.status_code == 202, run.text
    events = _sse(client, run.json()["id"])
    assert events[-1]["data"]["status"] == "done", events[-1]
    result = client.get(f"/api/runs/{run.json()['id']}").json()["result"]
    demo = result["demonstration"]
    assert demo["source"] == "recording" and demo["recording"] == rec["id"]
    assert demo["duration_s"] == pytest.approx(t[-1], abs=1e-9)
    late = client.post("/api/runs", json={"experiment": "via-point", "config": {
        **SMALL_VIA_POINT, "costs": {"via_point": [0.55, 0.45], "via_time": 2.0},
        "demonstration": {"recording": rec["id"]}}})
    assert late.status_code == 422 and "after the demonstration's end" in late.json()["detail"]
