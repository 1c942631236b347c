"""REST and the studio are two front ends over one service: the same input gives the same result.

The studio is a real viser server in the app's lifespan; its tabs are driven by the methods
their buttons call.
"""

from __future__ import annotations

import json
import shutil
import time
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.errors import InvalidData, RecordingFormatError
from core.experiments.registry import EXPERIMENTS
from core.io import check_name, save_recording, validate_recording
from server.app import create_app
from server.store import RunEvent
from tests.server.conftest import make_recording
from tests.server.fake_experiments import COUNT

KINDS = ("psm", "dmp", "aldmp", "phmm")


@pytest.fixture
def both(settings, embedded):
    """A REST client and the live studio of one app."""
    app = create_app(settings.replace(recordings_dir=embedded),
                     experiments={**EXPERIMENTS, "count": COUNT})
    with TestClient(app) as client:
        yield client, app.state.studio


@pytest.mark.parametrize("kind", KINDS)
def test_every_model_kind_trains_the_same_over_rest_and_in_the_studio(both, kind) -> None:
    client, studio = both
    tab = studio.models_tab
    tab.kind.value, tab.action.value = kind, "pour"
    from_studio = tab.train()
    assert from_studio is not None, studio.status_line.content
    ids = sorted(from_studio.recordings)
    assert ids == ["milk-00", "milk-01", "milk-02", "peg-00"]  # every labelled recording
    r = client.post("/api/models", json={"kind": kind, "action": "pour", "recordings": ids})
    assert r.status_code == 201, r.text
    from_rest = client.get(f"/api/models/{r.json()['id']}").json()
    studio_read = client.get(f"/api/models/{from_studio.id}").json()
    assert studio_read["body"] == from_rest["body"] and studio_read["body"][kind]
    assert studio_read["params"] == from_rest["params"]
    assert studio_read["summary"] == from_rest["summary"]
    listed = {m["id"]: m["kind"] for m in client.get("/api/models").json()}
    assert listed == {from_studio.id: kind, from_rest["id"]: kind}


def _zip_of(tmp_path: Path, rid: str) -> bytes:
    folder = save_recording(tmp_path / "made", make_recording(rid, "milk", frames=30))
    archive = shutil.make_archive(str(tmp_path / rid), "zip", Path(folder).parent,
                                  Path(folder).name)
    return Path(archive).read_bytes()


def _folder_contents(folder: Path) -> dict[str, bytes | dict]:
    out: dict[str, bytes | dict] = {}
    for p in sorted(folder.iterdir()):
        if p.name == "recording.json":
            meta = json.loads(p.read_text())
            meta.pop("id")  # each upload gets a fresh id, and nothing else differs
            out[p.name] = meta
        else:
            out[p.name] = p.read_bytes()
    return out


def test_an_upload_over_rest_and_in_the_studio_leaves_the_same_folder_and_row(
        both, tmp_path: Path) -> None:
    client, studio = both
    content = _zip_of(tmp_path, "cup-01")
    r = client.post("/api/recordings", files={"files": ("cup-01.zip", content)})
    assert r.status_code == 201, r.text
    via_studio = studio.library_tab.upload_file("cup-01.zip", content)
    assert via_studio is not None, studio.status_line.content
    via_rest = studio.ctx.store.get_recording(r.json()["id"])
    assert via_rest.id != via_studio.id
    assert _folder_contents(Path(via_rest.path)) == _folder_contents(Path(via_studio.path))
    plain = ("task", "source", "fps", "frames", "meta")
    assert {k: getattr(via_rest, k) for k in plain} == {k: getattr(via_studio, k) for k in plain}
    assert client.get(f"/api/recordings/{via_studio.id}").json() | {"id": None} == \
        r.json() | {"id": None}


def test_a_rejected_upload_in_the_studio_keeps_nothing(both) -> None:
    client, studio = both
    before = client.get("/api/recordings").json()["total"]
    assert studio.library_tab.upload_file("junk.zip", b"not a zip") is None
    assert "Upload rejected" in studio.status_line.content
    assert client.get("/api/recordings").json()["total"] == before
    uploads = studio.ctx.library.uploads
    assert not uploads.exists() or not any(p.is_file() for p in uploads.rglob("*"))


@pytest.mark.parametrize("name", ["pour  tea", " pour", "pour/tea", "x" * 65])
def test_a_label_the_format_rejects_is_rejected_by_rest_with_the_same_message(
        client: TestClient, tmp_path: Path, name: str) -> None:
    with pytest.raises(InvalidData) as rule:
        check_name(name, "action")
    reason = str(rule.value).removeprefix("action ")
    folder = save_recording(tmp_path / "fmt", make_recording("fmt-00", frames=30))
    meta = json.loads((folder / "recording.json").read_text())
    meta["labels"] = [{"action": name, "start": 0, "end": 5}]
    (folder / "recording.json").write_text(json.dumps(meta))
    with pytest.raises(RecordingFormatError) as fmt:
        validate_recording(folder)
    r = client.put("/api/recordings/milk-00/labels",
                   json={"segments": [{"action": name, "start": 0, "end": 5}]})
    assert r.status_code == 422
    assert str(fmt.value).endswith(reason) and r.json()["detail"].endswith(reason)
    assert client.get("/api/recordings/milk-00/labels").json()["segments"][0]["action"] == \
        "reach"  # unchanged


def test_a_name_with_an_inner_space_is_a_label_everywhere(client: TestClient) -> None:
    r = client.put("/api/recordings/milk-00/labels",
                   json={"segments": [{"action": "pour tea", "start": 2, "end": 9}]})
    assert r.status_code == 200 and r.json()["segments"] == [
        {"action": "pour tea", "start": 2, "end": 9}]


def test_nested_and_dotted_run_configs_are_stored_nested_the_same(client: TestClient) -> None:
    nested = client.post("/api/runs", json={"experiment": "count", "config": {
        "steps": 2, "scale": {"factor": 2.0}}})
    dotted = client.post("/api/runs", json={"experiment": "count", "config": {
        "steps": 2, "scale.factor": 2.0}})
    assert nested.status_code == dotted.status_code == 202, (nested.text, dotted.text)
    assert nested.json()["config"] == dotted.json()["config"]
    assert nested.json()["config"]["scale"] == {"factor": 2.0}


@pytest.mark.parametrize(("config", "words"), [
    ({"scale": {"factor": 20}}, "scale.factor must be <= 10.0, got 20.0"),
    ({"scale.factor": 0}, "scale.factor must be > 0.0, got 0.0"),
    ({"steps": 10**12}, "steps must be <= 100000"),
    ({"scale": {"facto": 1}}, "known fields under scale"),
])
def test_out_of_bounds_run_configs_are_refused_over_rest_and_in_the_studio(
        both, config, words) -> None:
    client, studio = both
    r = client.post("/api/runs", json={"experiment": "count", "config": config})
    assert r.status_code == 422 and words in r.json()["detail"]
    learn = studio.learn_tab
    learn.experiment.value = "count"
    learn._build_params()
    flat = {k: v for k, v in config.items() if not isinstance(v, dict)}
    flat |= {f"{k}.{kk}": vv for k, v in config.items() if isinstance(v, dict)
             for kk, vv in v.items()}
    shown = {**{k: h.value for k, h in learn.params.items()}, **flat}
    for key in list(learn.params):
        learn.params[key].remove()
    learn.params = {k: _Fixed(v) for k, v in shown.items()}
    assert learn.start() is None
    assert words in studio.status_line.content
    assert client.get("/api/runs").json() == []


class _Fixed:
    """A stand-in for a number input whose value a person typed (bypassing its min/max)."""

    def __init__(self, value: object) -> None:
        self.value = value

    def remove(self) -> None:
        """Nothing to remove."""


def test_the_studio_inputs_carry_the_declared_bounds(both) -> None:
    _, studio = both
    learn = studio.learn_tab
    learn.experiment.value = "count"
    learn._build_params()
    steps = learn.params["steps"]
    assert (steps.min, steps.max) == (0, 100_000)
    assert learn.params["scale.factor"].max == 10.0


def test_the_openapi_page_shows_each_experiments_config_with_bounds(client: TestClient) -> None:
    spec = client.get("/openapi.json").json()
    configs = spec["components"]["schemas"]["RunIn"]["properties"]["config"]
    by_title = {s["title"]: s for s in configs["oneOf"]}
    count = by_title["CountConfig"]
    assert count["properties"]["steps"]["maximum"] == 100_000
    assert count["properties"]["scale"]["properties"]["factor"]["exclusiveMinimum"] == 0.0
    assert {"ViaPointConfig", "LiquidConfig", "HumanoidConfig", "KitchenConfig"} <= set(by_title)


def test_the_cli_refuses_an_out_of_bounds_field_with_its_bound(capsys) -> None:
    from server.cli import main

    assert main(["experiment", "via-point", "--set", "learner.iterations=0"]) == 2
    err = capsys.readouterr().err
    assert "learner.iterations must be >= 1, got 0" in err
    assert main(["experiment", "via-point", "--set", "learner.iteration=3"]) == 2
    assert "known fields under learner" in capsys.readouterr().err


def test_the_cli_lists_nested_fields_with_their_bounds(capsys) -> None:
    from server.cli import main

    assert main(["experiment", "via-point", "--show-config"]) == 0
    rows = {line.split()[0]: line for line in capsys.readouterr().out.splitlines()}
    assert ">= 1 and <= 10000" in rows["learner.iterations"]
    assert "learner" not in rows  # groups are expanded into their fields


def test_a_nested_cli_config_round_trips_through_the_result(tmp_path: Path) -> None:
    from server.cli import main

    out = tmp_path / "vp"
    assert main(["experiment", "via-point", "--out", str(out), "--set", "series=1",
                 "--set", "learner.iterations=2", "--set", "learner.rollouts_per_iteration=3",
                 "--set", "learner.n_best=3", "--set", "methods=pi2"]) == 0
    config = json.loads((out / "result.json").read_text())["config"]
    assert config["learner"]["iterations"] == 2 and config["series"] == 1
    assert config["methods"] == ["pi2"]


def test_a_demonstration_is_resolved_to_its_folder_and_checked_before_queueing(
        client: TestClient, embedded: Path) -> None:
    r = client.post("/api/runs", json={"experiment": "count", "config": {
        "steps": 1, "demonstration": {"recording": "milk-01", "start": 10}}})
    assert r.status_code == 202, r.text
    demo = r.json()["config"]["demonstration"]
    assert demo == {"recording": "milk-01", "start": 10, "end": 60,
                    "path": str((embedded / "milk-01").resolve())}
    missing = client.post("/api/runs", json={"experiment": "count", "config": {
        "demonstration": {"recording": "nope"}}})
    assert missing.status_code == 404 and "nope" in missing.json()["detail"]
    no_video = client.post("/api/runs", json={"experiment": "count", "config": {
        "demonstration": {"recording": "peg-00"}}})
    assert no_video.status_code == 422 and "has no video" in no_video.json()["detail"]
    outside = client.post("/api/runs", json={"experiment": "count", "config": {
        "demonstration": {"recording": "milk-01", "start": 50, "end": 70}}})
    assert outside.status_code == 422 and "inside recording 'milk-01'" in outside.json()["detail"]
    path = client.post("/api/runs", json={"experiment": "count", "config": {
        "demonstration": {"recording": "milk-01", "path": "/etc"}}})
    assert path.status_code == 422 and "set by the server" in path.json()["detail"]
    assert len(client.get("/api/runs").json()) == 1


def _within(predicate, seconds: float = 2.5) -> bool:
    import time

    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return predicate()


def test_the_models_tab_keeps_up_with_models_and_actions_made_over_rest(both) -> None:
    client, studio = both
    tab = studio.models_tab
    r = client.post("/api/models", json={"kind": "psm", "action": "pour",
                                         "recordings": ["milk-00", "milk-01"]})
    assert r.status_code == 201
    assert _within(lambda: r.json()["id"] in tab.listing.content), tab.listing.content
    client.put("/api/recordings/milk-02/labels",
               json={"segments": [{"action": "stir tea", "start": 0, "end": 20}]})
    assert _within(lambda: "stir tea" in tab.action.options), tab.action.options


def test_a_too_short_segment_is_named_and_its_recording_can_be_left_out(both) -> None:
    client, studio = both
    client.put("/api/recordings/milk-02/labels",
               json={"segments": [{"action": "pour", "start": 59, "end": 60}]})
    tab = studio.models_tab
    tab.kind.value, tab.action.value = "psm", "pour"
    assert tab.train() is None
    message = studio.status_line.content
    assert "'pour' [59, 60) of 'milk-02'" in message and "leave" in message
    tab.leave_out.value = "milk-02"
    row = tab.train()
    assert row is not None and "milk-02" not in row.recordings
    tab.leave_out.value = "milk-02, nope"
    assert tab.train() is None and "nope" in studio.status_line.content


def test_a_demonstration_picked_in_the_learn_tab_reaches_the_run(both, embedded: Path) -> None:
    client, studio = both
    learn = studio.learn_tab
    learn.experiment.value = "count"
    learn._build_params()
    assert learn.demonstration.folder.visible
    picker = learn.demonstration
    assert _within(lambda: "milk-01" in picker.recording.options)
    picker.recording.value = "milk-01"
    assert _within(lambda: "pour [20, 40)" in picker.segment.options), picker.segment.options
    picker.segment.value = "pour [20, 40)"
    row = learn.start()
    assert row is not None, studio.status_line.content
    demo = client.get(f"/api/runs/{row.id}").json()["config"]["demonstration"]
    assert demo == {"recording": "milk-01", "start": 20, "end": 40,
                    "path": str((embedded / "milk-01").resolve())}
    picker.recording.value = "peg-00"  # no video: the count experiment refuses it
    assert _within(lambda: picker.value() is not None and picker.value()["recording"] == "peg-00")
    assert learn.start() is None and "has no video" in studio.status_line.content


def test_the_learning_curves_scale_is_finite_with_gaps_in_its_series(both) -> None:
    _, studio = both
    learn = studio.learn_tab
    row = studio.ctx.runner.submit("count", {"steps": 1})
    assert _within(lambda: studio.ctx.store.get_run(row.id).status == "done", 30)
    time.sleep(0.6)  # the tab's own redraw of the finished run is over: draw ours
    events = [RunEvent(row.id, k + 1, k, {"iteration": float(k), "cost_mean": 10.0 / (k + 1),
                                          "series": 0.0, "phase": 1.0 if k < 3 else 2.0})
              for k in range(8)]
    learn._draw(row.id, events)
    lo, hi = learn.chart.scales["y"]["range"]
    assert np.isfinite([lo, hi]).all() and lo < 10.0 / 8 and hi > 10.0
    assert any(np.isnan(np.asarray(d, float)).any() for d in learn.chart.data[1:])  # gaps
    assert learn.chart.axes[1]["label"].startswith("cost_mean")


def test_a_motion_demonstration_shows_its_skeleton_moving_beside_the_robot(
        settings, tmp_path: Path) -> None:
    from core.motion.examples import write_motion_examples

    root = tmp_path / "motions"
    write_motion_examples(root)
    app = create_app(settings.replace(recordings_dir=root))
    with TestClient(app):
        learn = app.state.studio.learn_tab
        learn.experiment.value = "humanoid"
        learn._build_params()
        picker = learn.demonstration
        assert _within(lambda: "mocap-punch" in picker.recording.options)
        picker.recording.value = "mocap-punch"
        assert _within(lambda: learn.skeleton.stream is not None)
        picker.segment.value = next(o for o in picker.segment.options if o.startswith("punch"))
        assert _within(lambda: learn.skeleton.duration > 0.5)
        scene = app.state.studio.server.scene
        assert scene.get_handle_by_name("/demonstration/bones") is not None
        seen = set()
        assert _within(lambda: seen.add(round(learn.skeleton.time, 2)) or len(seen) > 3, 5.0)
