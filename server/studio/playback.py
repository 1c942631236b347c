"""Playback of one recording on a time cursor: scene, RGB frame and plots move together.

The frame slider is the cursor: everything else (the scene, the RGB and depth frames, the event
and trajectory plots, the labelling timeline) follows its value. A ticker thread
advances it while playing, at ``speed`` times real time (0.25x-4x), in steps of whole frames.
A press or a drag on the event or the hand-path plot moves the cursor to the time under the
pointer (:mod:`server.studio.plot_scrub`). Cursor moves are serialised: hotkeys, the slider,
scrubbing and the ticker move it from different threads.

Scene: the recording's own coordinates (the kitchen table's frame, +Z up, metres) under
``/recording``: the hand path as a line; with a scene track (``scene.npz``, the kitchen
generator writes one) the recorded objects and hand under ``/recording/scene`` posed as MuJoCo
had them at the cursor's frame (:class:`SceneTrackView`); without one a table, the hand as a
sphere at the cursor and the object's position as a marker. A motion capture
(``skeleton.npz``) shows the person's skeleton under ``/recording/skeleton`` in its own
coordinates, posed at the cursor's time (:class:`SkeletonView`), over a floor instead of the
table; the cameras turn to the person (or back to the table) when the kind of scene changes.
The depth frame (colour-mapped, near = warm, black = no measurement) is drawn beside the RGB
frame. The playback state is shared by every browser tab (GUI elements on ``server.gui`` are).
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import cv2
import numpy as np
import viser
from viser import uplot

from core.errors import InvalidData
from core.io import DepthReader, FrameReader, Recording
from server.studio.charts import COLORS, axes, cursor_series, frame_trajectory, with_cursor
from server.studio.plot_scrub import read_scrub, send_scrub_script, x_scale
from server.studio.scene_track_view import SceneTrackView
from server.studio.skeleton_view import SkeletonView

__all__ = ["Playback", "SPEEDS", "FrameSource", "EVENTS_TITLE", "PATH_TITLE", "SCENE_ROOT",
           "SKELETON_ROOT"]

SPEEDS = ("0.25x", "0.5x", "1x", "2x", "4x")
_TICK_S = 0.05
_BLANK = np.full((120, 160, 3), 235, np.uint8)
_DEPTH_RANGE_M = (0.3, 2.5)  # [m] the colour map's near and far ends
SCENE_ROOT = "/recording/scene"
SKELETON_ROOT = "/recording/skeleton"
_PERSON_VIEW = (2.6, -2.6, 1.2)  # [m] the camera's offset from a person's middle
EVENTS_TITLE = "Events"
PATH_TITLE = "Hand path [m]"


def depth_colours(depth: np.ndarray, height: int) -> np.ndarray:
    """Depth (H, W) [m] as (height, W', 3) uint8 RGB: turbo map, near warm, 0 = black."""
    near, far = _DEPTH_RANGE_M
    unit = np.clip((far - depth) / (far - near), 0.0, 1.0)
    bgr = cv2.applyColorMap((255 * unit).astype(np.uint8), cv2.COLORMAP_TURBO)
    bgr[depth <= 0] = 0
    if bgr.shape[0] != height:
        width = max(1, round(bgr.shape[1] * height / bgr.shape[0]))
        bgr = cv2.resize(bgr, (width, height), interpolation=cv2.INTER_NEAREST)
    return np.ascontiguousarray(bgr[:, :, ::-1])


def _xyz(a: np.ndarray) -> tuple[float, float, float]:
    """The first three entries of ``a`` as a point [m]."""
    return float(a[0]), float(a[1]), float(a[2])


class FrameSource:
    """The RGB frames of a recording for the cursor, or a grey placeholder without video.

    A thin shell over :class:`core.io.FrameReader`, which decodes (the studio opens no video
    itself): frames that follow each other are read on without seeking.
    """

    def __init__(self, rec: Recording) -> None:
        self.rec = rec
        self._reader = FrameReader(rec)

        self._depth = DepthReader(rec)

    def frame(self, k: int) -> np.ndarray:
        """Frame ``k`` as (H, W, 3) uint8 RGB, or a grey placeholder without video."""
        if not self.rec.has_video:
            return _BLANK
        return self._reader.frame(int(k))

    def frame_with_depth(self, k: int) -> np.ndarray:
        """Frame ``k`` with its colour-mapped depth frame beside it (when there is depth)."""
        rgb = self.frame(k)
        if not self.rec.has_depth:
            return rgb
        return np.concatenate([rgb, depth_colours(self._depth.frame(int(k)), rgb.shape[0])],
                              axis=1)

    def close(self) -> None:
        """Release the video and the depth archive."""
        self._reader.close()
        self._depth.close()


class Playback:
    """The cursor, its controls and everything drawn at it.

    Args:
        server: the viser server; the controls go into the GUI container active at creation.
    """

    def __init__(self, server: viser.ViserServer) -> None:
        self.server = server
        self.rec: Recording | None = None
        self.playing = False
        self._frames: FrameSource | None = None
        self._traj: np.ndarray | None = None
        self.scene_view: SceneTrackView | None = None
        self.skeleton = SkeletonView(server, SKELETON_ROOT, bay=(0.0, 0.0, 0.0), anchored=False)
        self._framed = "table"  # what the cameras were last pointed at (the studio's first view)
        self._table_view = (np.asarray(server.initial_camera.position, float),
                            np.asarray(server.initial_camera.look_at, float))
        self._listeners: list[Callable[[int], None]] = []
        self._stop = threading.Event()
        self._acc = 0.0
        # One cursor move at a time: viser runs each hotkey's callback on its own pool thread,
        # and a listener that sets a slider of its own (the Label tab's) seeks back to the
        # frame it was shown; interleaved, two steps could land one frame or move backwards.
        self._cursor = threading.RLock()
        self._build()
        self._thread = threading.Thread(target=self._tick, name="studio-playback", daemon=True)
        self._thread.start()

    # -- GUI ---------------------------------------------------------------------------------

    def _build(self) -> None:
        gui = self.server.gui
        self.title = gui.add_markdown("*No recording selected.*")
        self.slider = gui.add_slider("Frame", min=0, max=1, step=1, initial_value=0,
                                     disabled=True)
        self.play_button = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY,
                                          hint="space: play / pause")
        self.speed = gui.add_dropdown("Speed", SPEEDS, initial_value="1x")
        self.image = gui.add_image(_BLANK, label="RGB | depth", format="jpeg", jpeg_quality=80)
        self.events_chart = gui.add_uplot(*self._empty_chart("events"), height=140,
                                          title=EVENTS_TITLE)
        self.traj_chart = gui.add_uplot(*self._empty_chart("x"), height=180,
                                        title=PATH_TITLE)
        gui.add_markdown("<sub>Press or drag on a plot to move the cursor; "
                         "&larr; / &rarr; step a frame, space plays.</sub>")
        self.scrub = gui.add_text("Plot scrub", "", visible=False)
        self.scrub.on_update(lambda _: self._on_scrub(self.scrub.value))
        send_scrub_script(self.server, (EVENTS_TITLE, PATH_TITLE), self.scrub._impl.uuid)
        self.slider.on_update(lambda _: self._show(self.frame))  # the value now, not then
        self.play_button.on_click(lambda _: self.toggle())
        self._add_hotkeys()

    def _add_hotkeys(self) -> None:
        gui = self.server.gui
        gui.add_command("Play / pause", hotkey="space").on_trigger(lambda _: self.toggle())
        gui.add_command("Previous frame", hotkey="arrowleft").on_trigger(lambda _: self.step(-1))
        gui.add_command("Next frame", hotkey="arrowright").on_trigger(lambda _: self.step(1))

    @staticmethod
    def _empty_chart(label: str) -> tuple[tuple[np.ndarray, ...], tuple[uplot.Series, ...]]:
        cur, _ = cursor_series()
        return ((np.zeros(2), np.zeros(2), np.full(2, np.nan)),
                (uplot.Series(label="t [s]"), uplot.Series(label=label), cur))

    # -- public ------------------------------------------------------------------------------

    @property
    def frame(self) -> int:
        """The cursor's frame index."""
        return int(self.slider.value)

    def on_frame(self, listener: Callable[[int], None]) -> None:
        """Call ``listener(k)`` after every cursor move."""
        self._listeners.append(listener)

    def load(self, rec: Recording) -> None:
        """Show ``rec`` from frame 0 (paused)."""
        with self._cursor:
            self._load_locked(rec)

    def _load_locked(self, rec: Recording) -> None:
        self.playing = False
        if self._frames is not None:
            self._frames.close()
        self.rec, self._frames = rec, FrameSource(rec)
        self._traj = (frame_trajectory(rec.t, rec.position, rec.frame_count, rec.fps)
                      if rec.position is not None and rec.t is not None else None)
        duration = (rec.frame_count - 1) / rec.fps
        self.title.content = (f"**{rec.id}** &nbsp; {rec.task} · {rec.source} · "
                              f"{rec.frame_count} frames · {duration:.1f} s @ {rec.fps:g} fps")
        self._draw_scene(rec)
        self._setup_charts(rec)
        self.image.visible = rec.has_video or rec.has_depth  # a motion capture has no frames
        self.slider.disabled = False
        self.slider.max = max(1, rec.frame_count - 1)
        if self.slider.value != 0:
            self.slider.value = 0
        else:
            self._show(0)

    def seek(self, k: int) -> None:
        """Move the cursor to frame ``k`` (clamped)."""
        with self._cursor:
            if self.rec is not None:
                self.slider.value = int(np.clip(k, 0, self.rec.frame_count - 1))

    def step(self, n: int) -> None:
        """Move the cursor ``n`` frames and pause."""
        with self._cursor:
            self.playing = False
            self._sync_button()
            self.seek(self.frame + n)

    def _on_scrub(self, value: str) -> None:
        """A press or drag on a time plot: pause and put the cursor under the pointer."""
        rec = self.rec
        if rec is None or not value:
            return
        try:
            k = read_scrub(value, rec.frame_count)
        except InvalidData:
            return  # not the script's message (the page sent something else): nothing moves
        with self._cursor:
            if self.playing:
                self.playing = False
                self._sync_button()
            self.seek(k)

    def toggle(self) -> None:
        """Play or pause; playing from the last frame starts again at 0."""
        if self.rec is None:
            return
        self.playing = not self.playing
        if self.playing and self.frame >= self.rec.frame_count - 1:
            self.seek(0)
        self._sync_button()

    def stop(self) -> None:
        """Stop the ticker thread."""
        self._stop.set()
        self._thread.join(timeout=2)
        if self._frames is not None:
            self._frames.close()

    # -- drawing -----------------------------------------------------------------------------

    def _sync_button(self) -> None:
        self.play_button.label = "Pause" if self.playing else "Play"
        self.play_button.icon = viser.Icon.PLAYER_PAUSE if self.playing else viser.Icon.PLAYER_PLAY

    def _draw_scene(self, rec: Recording) -> None:
        scene = self.server.scene
        if rec.skeleton is not None:  # a person: the skeleton over its floor, no table
            self.skeleton.show(rec.skeleton)
        else:
            self.skeleton.clear()
        self._frame_cameras(rec)
        if rec.scene is not None or rec.skeleton is not None:
            scene.remove_by_name("/recording/table")
        if rec.scene is not None:
            self.scene_view = SceneTrackView(scene, rec.scene, SCENE_ROOT)
        else:
            scene.remove_by_name(SCENE_ROOT)
            self.scene_view = None
        if rec.scene is None and rec.skeleton is None:
            scene.add_box("/recording/table", color=(158, 122, 84), dimensions=(1.2, 0.8, 0.04),
                          position=(0.0, 0.0, -0.02))
        if rec.position is not None and len(rec.position) > 1:
            path = rec.position[:: max(1, len(rec.position) // 400), :3]
            scene.add_spline_catmull_rom("/recording/path", points=path, color=(30, 110, 200),
                                         thickness=2.5, thickness_units="screen")
        self.hand = scene.add_icosphere("/recording/hand", radius=0.025, color=(230, 80, 40),
                                        visible=self._traj is not None and rec.scene is None
                                        and rec.skeleton is None)
        if (rec.scene is None and rec.object_position is not None
                and len(rec.object_position) >= 3):
            scene.add_icosphere("/recording/object", radius=0.02, color=(40, 170, 90),
                                position=_xyz(rec.object_position))
        else:
            scene.remove_by_name("/recording/object")

    def _frame_cameras(self, rec: Recording) -> None:
        """Point the browsers' cameras at a person, or back at the table, when that changes.

        A person is some 1.7 m tall and may stand anywhere in the capture's coordinates; the
        studio's first view is of a table at the origin. The camera moves only when a
        recording of the other kind is loaded, so a view the user chose stays between two
        recordings of one kind.
        """
        kind = "person" if rec.skeleton is not None else "table"
        if kind == self._framed:
            return
        self._framed = kind
        if rec.skeleton is not None:
            joints = rec.skeleton.positions
            target = np.r_[np.median(joints[..., :2].reshape(-1, 2), axis=0),
                           float(np.median(joints[..., 2]))]
            position = target + np.array(_PERSON_VIEW)
        else:
            position, target = self._table_view
        initial = self.server.initial_camera  # for browsers that connect later
        initial.position, initial.look_at = _xyz(position), _xyz(target)
        for client in self.server.get_clients().values():
            with client.atomic():
                client.camera.position = _xyz(position)
                client.camera.look_at = _xyz(target)

    def _setup_charts(self, rec: Recording) -> None:
        cur, scales = cursor_series()
        scales = {**scales, "x": x_scale(rec.frame_count, rec.fps)}  # what read_scrub inverts
        tf = np.arange(rec.frame_count) / rec.fps
        events = rec.events.astype(float) if rec.events is not None else np.zeros(len(tf))
        self._event_series = (tf, [events])
        self.events_chart.series = (uplot.Series(label="t [s]"),
                                    uplot.Series(label="event", stroke="#d62728", width=1.5),
                                    cur)
        self.events_chart.scales = {**scales, "y": uplot.Scale(auto=False, range=(-0.05, 1.05))}
        traj = self._traj if self._traj is not None else np.zeros((len(tf), 1))
        self._traj_series = (tf, [traj[:, d] for d in range(traj.shape[1])])
        names = "xyz" if traj.shape[1] == 3 else [f"q{d}" for d in range(traj.shape[1])]
        self.traj_chart.series = (uplot.Series(label="t [s]"),
                                  *(uplot.Series(label=str(n), stroke=COLORS[d % len(COLORS)],
                                                 width=1.5) for d, n in enumerate(names)),
                                  cur)
        self.traj_chart.scales = scales
        self.events_chart.axes = axes("t [s]", "event")
        self.traj_chart.axes = axes("t [s]", "hand [m]" if traj.shape[1] == 3 else "q")

    def _show(self, k: int) -> None:
        with self._cursor:
            self._show_locked(k)

    def _show_locked(self, k: int) -> None:
        rec = self.rec
        if rec is None or not 0 <= k < rec.frame_count:
            return
        if self._traj is not None:
            self.hand.position = _xyz(self._traj[k])
        if self.scene_view is not None:
            self.scene_view.show(k)
        if rec.skeleton is not None:  # frame k is at k / fps on the skeleton's own clock
            self.skeleton.pose(k / rec.fps - float(rec.skeleton.t[0]))
        assert self._frames is not None
        if self.image.visible:
            self.image.image = self._frames.frame_with_depth(k)
        self.events_chart.data = with_cursor(self._event_series[0], self._event_series[1], k)
        self.traj_chart.data = with_cursor(self._traj_series[0], self._traj_series[1], k)
        for listener in list(self._listeners):
            listener(k)

    def _tick(self) -> None:
        while not self._stop.wait(_TICK_S):
            rec = self.rec
            if not self.playing or rec is None:
                self._acc = 0.0
                continue
            self._acc += _TICK_S * rec.fps * float(self.speed.value.rstrip("x"))
            n, self._acc = int(self._acc), self._acc - int(self._acc)
            with self._cursor:
                if n and self.frame + n >= rec.frame_count - 1:
                    self.seek(rec.frame_count - 1)
                    self.playing = False
                    self._sync_button()
                elif n:
                    self.seek(self.frame + n)

