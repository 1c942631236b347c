"""Chromium: a person's motion picked in the Learn tab drives a humanoid run; both move.

The library holds a real motion capture (the embedded DeepMimic punch, :mod:`core.motion.
examples`). In the page the experiment ``humanoid``, the recording and its labelled segment
``punch`` are picked from the Learn tab's dropdowns and the run is started with the Start
button. While the demonstration is picked the person's skeleton stands in its bay; when the
run has sent its replay, the robot plays it and the skeleton follows on the replay's clock.
Movement is checked on viser's server-side state, the poses the browser is sent: the
skeleton's joints and the robot's body frames at several times of the replay's loop.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import numpy as np
import pytest
from fastapi.testclient import TestClient

from core.motion.examples import write_motion_examples
from server.app import create_app
from tests.browser.conftest import open_studio, open_tab, wait_until

RECORDING, SEGMENT = "mocap-punch", "punch [19, 48)"


@pytest.fixture
def studio_settings(settings, tmp_path: Path):
    root = tmp_path / "recordings"
    write_motion_examples(root)
    return settings.replace(recordings_dir=root, max_concurrent_runs=1)


def _pick(page, label: str, option: str) -> None:
    """Choose ``option`` in the dropdown labelled ``label``, as a person does."""
    page.get_by_role("combobox", name=label).click()
    page.get_by_role("option", name=option, exact=True).click()


def _samples(read, clock, n: int = 12, pause: float = 0.25) -> list[tuple[float, np.ndarray]]:
    """(clock(), read()) n times, ``pause`` s apart."""
    out = []
    for _ in range(n):
        out.append((float(clock()), np.array(read(), dtype=float)))
        time.sleep(pause)
    return out


def _current_points(scene, name: str) -> np.ndarray:
    """The points of the scene node ``name`` as it is now.

    A picked segment may be drawn more than once (the recording's first segment, then the one
    picked); each draw makes a new node of the same name, so a handle kept from before a
    redraw would show a skeleton that no longer moves. A redraw removes the node for an
    instant: look again then.
    """
    for _ in range(20):
        handle = scene.get_handle_by_name(name)
        if handle is not None:
            return np.array(handle.points, dtype=float)
        time.sleep(0.05)
    raise AssertionError(f"no scene node {name}")


def _spread(samples: list[tuple[float, np.ndarray]]) -> tuple[float, float]:
    """How far the clock went (max - min) and how far the poses moved from the first one."""
    times = [t for t, _ in samples]
    moved = max(float(np.abs(p - samples[0][1]).max()) for _, p in samples)
    return max(times) - min(times), moved


def test_a_demonstration_picked_in_the_learn_tab_drives_a_humanoid_run_and_both_move(
        browser, studio_settings, tmp_path: Path) -> None:
    app = create_app(studio_settings)
    with TestClient(app) as client:
        studio = app.state.studio
        learn = studio.learn_tab
        page = open_studio(browser, studio, timeout_ms=180_000)
        open_tab(page, "Learn")
        _pick(page, "Experiment", "humanoid")
        wait_until(lambda: "learner.iterations" in learn.params, 120, "humanoid's fields")
        _pick(page, "Recording", RECORDING)
        wait_until(lambda: SEGMENT in learn.demonstration.segment.options, 120, "segments")
        _pick(page, "Segment", SEGMENT)
        wait_until(lambda: learn.demonstration.value() == {
            "recording": RECORDING, "start": 19, "end": 48}, 120, "the picked segment")

        # before any run the skeleton stands in its bay and plays the segment by itself
        skeleton = learn.skeleton
        wait_until(lambda: skeleton.stream is not None, 60, "the skeleton")
        def bones() -> np.ndarray:
            return _current_points(studio.server.scene, "/demonstration/bones")

        duration, moved = _spread(_samples(bones, lambda: skeleton.time))
        assert duration > 0.3 and moved > 0.05, (duration, moved)
        page.screenshot(path=str(tmp_path / "teach_skeleton.png"))

        learn.params["learner.iterations"].value = 1  # a tiny run
        page.get_by_role("button", name="Start").click()
        wait_until(lambda: len(client.get("/api/runs").json()) == 1, 120, "the run over REST")
        run = client.get("/api/runs").json()[0]
        config = client.get(f"/api/runs/{run['id']}").json()["config"]
        assert config["demonstration"]["recording"] == RECORDING
        assert (config["demonstration"]["start"], config["demonstration"]["end"]) == (19, 48)
        page.get_by_text(re.compile(rf"{run['id']} humanoid: done")).wait_for(timeout=600_000)
        result = client.get(f"/api/runs/{run['id']}").json()["result"]
        assert RECORDING in result["motions"][0]["source"]

        # the run's replay: the robot's body frames move, and the skeleton with them on the
        # replay's clock (the demonstration's time is the replay's less its preroll)
        wait_until(lambda: learn.replay.replay is not None, 60, "the replay")
        replay = learn.replay
        start = float(replay.replay.params.get("demo_start_s", 0.0))
        hand = studio.server.scene.get_handle_by_name(f"{replay.robot_root}/r_elbow_roll_link")
        assert hand is not None
        pairs = []
        for _ in range(16):
            pairs.append((replay.time, skeleton.time, np.array(hand.position, dtype=float),
                          bones()))
            time.sleep(0.25)
        robot_t = [p[0] for p in pairs]
        assert max(robot_t) - min(robot_t) > 0.5, robot_t  # the replay plays
        hand_moved = max(float(np.linalg.norm(p[2] - pairs[0][2])) for p in pairs)
        bones_moved = max(float(np.abs(p[3] - pairs[0][3]).max()) for p in pairs)
        assert hand_moved > 0.02, hand_moved  # the robot's arm moves
        assert bones_moved > 0.05, bones_moved  # so does the person
        # one time cursor: whenever the demonstration is playing, skeleton = replay - preroll
        during = [(r, s) for r, s, _, _ in pairs if start + 0.05 < r < start + skeleton.duration]
        for r, s in during:
            assert s == pytest.approx(r - start, abs=0.3), (r, s, start)
        page.screenshot(path=str(tmp_path / "teach_replay.png"))
        page.close()
