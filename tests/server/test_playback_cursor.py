"""The playback cursor under concurrent moves: N frame steps at once move it N frames.

viser runs each hotkey's callback on a pool thread of its own, so keys pressed quickly (or an
arrow key held, which repeats) step the cursor from several threads at once. A listener that
seeks to the frame it was shown, as the Label tab's own frame slider does, must not pull the
cursor back to a frame an earlier step showed.
"""

from __future__ import annotations

import threading
import time

import pytest
import viser

from core.errors import InvalidData
from server.studio.playback import Playback
from server.studio.plot_scrub import read_scrub
from tests.conftest import free_port
from tests.server.conftest import make_recording

N_STEPS = 8


@pytest.fixture
def playback():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    pb = Playback(server)
    pb.load(make_recording("milk-00", "milk", frames=60, seed=0))
    yield pb
    pb.stop()
    server.stop()


def _echo(playback: Playback):
    """A listener like the Label tab's slider: shown frame k (slowly), it seeks to k."""
    def listener(k: int) -> None:
        time.sleep(0.02)
        playback.seek(k)
    return listener


def test_steps_from_many_threads_each_move_one_frame(playback) -> None:
    playback.on_frame(_echo(playback))
    start = threading.Barrier(N_STEPS)

    def press() -> None:
        start.wait()
        playback.step(1)

    threads = [threading.Thread(target=press) for _ in range(N_STEPS)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    assert playback.frame == N_STEPS
    shown = playback.traj_chart.data
    # the drawn cursor (sample k repeated, the cursor series 0 then 1 there) is at frame N
    k = int(next(i for i, v in enumerate(shown[-1]) if v == 0.0))
    assert shown[0][k] == pytest.approx(N_STEPS / 30.0)


def test_a_plot_scrub_maps_the_width_onto_the_frames_and_refuses_other_messages() -> None:
    assert read_scrub('{"x": 0}', 90) == 0
    assert read_scrub('{"x": 1}', 90) == 89
    assert read_scrub('{"x": 0.5056}', 90) == 45  # 0.5056 * 89 = 45.0
    assert read_scrub('{"x": 7}', 90) == 89  # clamped to the recording
    for bad in ('{"x": NaN}', '{"y": 0.5}', "[0.5]", "not json", '{"x": "' + "9" * 300 + '"}'):
        with pytest.raises(InvalidData):
            read_scrub(bad, 90)


def test_a_scrub_from_the_page_pauses_and_moves_the_cursor(playback) -> None:
    playback.playing = True
    playback.scrub.value = '{"id": "1", "x": 0.5}'
    assert playback.frame == round(0.5 * 59) and not playback.playing
    playback.scrub.value = '{"id": "2", "x": NaN}'  # not the script's: nothing moves
    assert playback.frame == round(0.5 * 59)
