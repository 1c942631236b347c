"""The studio's 3-D view of a kitchen recording: objects and hand where MuJoCo had them.

A recording is made by the real generator (:func:`core.sim.kitchen_dataset.make_recording`,
MuJoCo physics and rendering); while it runs, a spy on the scene's renderer copies MuJoCo's
body poses at the moment each video frame is rendered (frame k). The recording is written to
disk, loaded back and played in a real viser server; at several frames the server-side scene
nodes' poses must equal the poses the spy saw.
"""

from __future__ import annotations

import numpy as np
import pytest
import viser

from core.errors import RecordingFormatError
from core.io import load_recording, save_recording
from core.io.scene_track import check_scene_arrays
from core.sim import kitchen_dataset as kd
from core.sim.kitchen.scene import KitchenScene
from server.studio.playback import SCENE_ROOT, Playback
from tests.conftest import free_port

_BODIES = ("hand", "chocobox", "lid")  # the box task: the hand lifts the lid off the box


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A box recording on disk and MuJoCo's body poses at each rendered frame."""
    seen: list[dict[str, tuple[np.ndarray, np.ndarray]]] = []
    real = KitchenScene.render_rgbd

    def spy(self: KitchenScene):
        poses = {}
        for name in _BODIES:
            b = self._body(name)
            poses[name] = (self.data.xpos[b].copy(), self.data.xquat[b].copy())
        seen.append(poses)
        return real(self)

    mp = pytest.MonkeyPatch()
    mp.setattr(KitchenScene, "render_rgbd", spy)
    try:
        rec = kd.make_recording("box", 0, seed=3)
    finally:
        mp.undo()
    root = tmp_path_factory.mktemp("rec")
    save_recording(root, rec)
    return load_recording(root / rec.id), seen


@pytest.fixture
def server():
    srv = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    yield srv
    srv.stop()


def test_scene_nodes_carry_mujocos_poses_at_each_frame(recorded, server) -> None:
    rec, seen = recorded
    assert rec.scene is not None and "scene.npz" in rec.files
    assert len(seen) == rec.frame_count == rec.scene.frame_count
    playback = Playback(server)
    try:
        playback.load(rec)
        lid_rise = max(np.linalg.norm(p["lid"][0] - seen[0]["lid"][0]) for p in seen)
        assert lid_rise > 0.05  # the lid is carried: the frames below differ from frame 0
        last = rec.frame_count - 1
        for k in (0, last // 3, last // 2, (2 * last) // 3, last):
            playback.seek(k)
            for name in _BODIES:
                handle = server.scene.get_handle_by_name(f"{SCENE_ROOT}/{name}")
                assert handle is not None, name
                pos, quat = seen[k][name]
                np.testing.assert_allclose(handle.position, pos, atol=1e-5,
                                           err_msg=f"{name} at frame {k}")
                # q and -q are one rotation
                sign = np.sign(np.dot(handle.wxyz, quat)) or 1.0
                np.testing.assert_allclose(sign * np.asarray(handle.wxyz), quat, atol=1e-5,
                                           err_msg=f"{name} at frame {k}")
        shapes = [n for n in playback.scene_view.shape_nodes if n.startswith(f"{SCENE_ROOT}/lid/")]
        assert shapes and server.scene.get_handle_by_name(shapes[0]) is not None
        # the depth frame is drawn beside the RGB frame
        assert playback.image.image.shape[1] == 2 * rec.camera.width
    finally:
        playback.stop()


def test_a_scene_file_that_does_not_fit_the_recording_is_refused(recorded) -> None:
    rec, _ = recorded
    arrays = rec.scene.to_arrays()
    check_scene_arrays(arrays, rec.frame_count)
    with pytest.raises(RecordingFormatError, match="body_pos"):
        check_scene_arrays(arrays, rec.frame_count + 1)
    bad = dict(arrays, geom_type=np.array(["box"] * (len(arrays["geom_type"]) - 1) + ["mesh"]))
    with pytest.raises(RecordingFormatError, match="mesh"):
        check_scene_arrays(bad, rec.frame_count)
    bad = dict(arrays, geom_body=np.full_like(arrays["geom_body"], len(arrays["body_names"])))
    with pytest.raises(RecordingFormatError, match="geom_body"):
        check_scene_arrays(bad, rec.frame_count)
    nan = arrays["body_pos"].copy()
    nan[3, 0, 1] = np.nan
    with pytest.raises(RecordingFormatError, match="NaN"):
        check_scene_arrays(dict(arrays, body_pos=nan), rec.frame_count)
