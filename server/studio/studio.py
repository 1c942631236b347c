"""The studio: a viser server in the same process as the REST API, on the same objects.

The scene shows a MuJoCo model through :class:`MujocoScene` and the recording being played
back. The GUI has the tabs Library (recordings, playback), Label (action segments), Models
(training, PSM bars, confusion, speed profile) and Learn (runs, live learning curves). Each tab
calls the services the REST routes call (:mod:`server.services`, on the same
:class:`~server.services.Context`), so what is done in the browser is seen over REST and the
other way round: a ticker
thread re-reads the listing and the shown labels about once a second and redraws the learning
curve a few times a second. GUI elements live on ``server.gui``: every browser tab sees the same
recordings, playback, labels and runs.

viser runs on its own thread and port; it may move to the next free port when the asked one is
taken, so :attr:`Studio.port` is read back from the server. Without a context
(``Studio(host, port)``) the studio shows the robot and empty tabs.
"""

from __future__ import annotations

import threading
import time
import traceback

import mujoco
import viser

from core.errors import NotFound
from core.sim.studio_arm import studio_arm_model
from server.services import Context, recordings
from server.studio.keyboard import keep_arrow_keys_off_the_camera
from server.studio.label_tab import LabelTab
from server.studio.learn_tab import LearnTab
from server.studio.library_tab import LibraryTab
from server.studio.models_tab import ModelsTab
from server.studio.mujoco_scene import MujocoScene
from server.studio.playback import Playback
from server.studio_guard import guard_studio

__all__ = ["Studio", "TAB_NAMES"]

TAB_NAMES = ("Library", "Label", "Models", "Learn")
_NOTES = {
    "Library": "Recordings of demonstrations appear here.",
    "Label": "Select a recording to label its action segments.",
    "Models": "Train models of the labelled actions.",
    "Learn": "Start a learning run and watch its curve.",
}
_SYNC_S = 0.25


class Studio:
    """The viser studio.

    Args:
        host: interface to bind (viser binds all interfaces unless told otherwise).
        port: first port to try.
        context: the server's services (None: the robot and tabs without content).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 8080,
                 context: Context | None = None) -> None:
        self.host = host
        self.requested_port = port
        self.ctx = context
        self.server: viser.ViserServer | None = None
        self.scene: MujocoScene | None = None
        self.tabs: dict[str, viser.GuiTabHandle] = {}
        self.playback: Playback | None = None
        self.library_tab: LibraryTab | None = None
        self.label_tab: LabelTab | None = None
        self.models_tab: ModelsTab | None = None
        self.learn_tab: LearnTab | None = None
        self.status_line: viser.GuiMarkdownHandle | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._ticker: threading.Thread | None = None

    @property
    def port(self) -> int:
        """The port viser really listens on."""
        if self.server is None:
            raise RuntimeError("the studio is not running")
        return self.server.get_port()

    @property
    def url(self) -> str:
        """Where a browser opens the studio."""
        host = "127.0.0.1" if self.host in ("0.0.0.0", "::") else self.host
        return f"http://{host}:{self.port}"

    def start(self) -> None:
        """Start viser, draw the default robot, build the tabs and the sync ticker."""
        self.server = viser.ViserServer(host=self.host, port=self.requested_port, verbose=False,
                                        label="Apprentice studio")
        guard_studio(self.server)  # loopback Host names, no cross-site websocket
        self.server.gui.configure_theme(control_width="large", dark_mode=False,
                                        show_logo=False)
        self.server.scene.set_up_direction("+z")
        self.server.initial_camera.position = (1.1, -1.1, 1.0)
        self.server.initial_camera.look_at = (0.0, 0.0, 0.45)
        self.server.scene.add_light_hemisphere("/light", intensity=1.5)
        self.show_model(studio_arm_model())
        keep_arrow_keys_off_the_camera(self.server)
        self._build_tabs()
        self._ticker = threading.Thread(target=self._tick, name="studio-sync", daemon=True)
        self._ticker.start()

    def stop(self) -> None:
        """Stop the ticker, the playback and viser; release the port."""
        self._stop.set()
        if self._ticker is not None:
            self._ticker.join(timeout=5)
        if self.learn_tab is not None:
            self.learn_tab.close()
        if self.playback is not None:
            self.playback.stop()
        if self.server is not None:
            self.server.stop()
            self.server = None

    def show_model(self, model: mujoco.MjModel) -> MujocoScene:
        """Replace the robot in the scene by ``model`` and return the bridge."""
        assert self.server is not None
        with self._lock:
            if self.scene is not None:
                self.server.scene.remove_by_name("/robot")
            self.scene = MujocoScene(self.server.scene, model, root="/robot")
        return self.scene

    def set_status(self, text: str) -> None:
        """Show one line of what the studio is doing (training, runs, uploads)."""
        if self.status_line is not None:
            self.status_line.content = f"<sub>{text}</sub>" if text else ""

    def select(self, recording_id: str) -> None:
        """Play back a recording and label it (as picking it in the Library tab does)."""
        assert self.ctx is not None and self.playback is not None
        rec = recordings.load(self.ctx, recording_id)
        if self.scene is not None:
            self.scene.set_all_visible(False)
        self.playback.load(rec)
        if self.label_tab is not None:
            self.label_tab.show(rec)
        self.set_status(f"Showing {rec.id}.")

    # -- building ----------------------------------------------------------------------------

    def _build_tabs(self) -> None:
        assert self.server is not None
        gui = self.server.gui
        self.status_line = gui.add_markdown("")
        group = gui.add_tab_group()
        for name in TAB_NAMES:
            self.tabs[name] = group.add_tab(name)
            with self.tabs[name]:
                gui.add_markdown(f"**{name}**: {_NOTES[name]}")
        if self.ctx is not None:
            self._build_library(self.ctx)
            with self.tabs["Learn"]:
                self.learn_tab = LearnTab(self.server, self.ctx, self.set_status)

    def _build_library(self, ctx: Context) -> None:
        assert self.server is not None
        with self.tabs["Library"]:
            self.library_tab = LibraryTab(self.server, ctx, self._on_select, self.set_status)
        with self.library_tab.playback_folder:
            self.playback = Playback(self.server)
        with self.tabs["Label"]:
            self.label_tab = LabelTab(self.server, ctx, self.playback, self.set_status)
        with self.tabs["Models"]:
            self.models_tab = ModelsTab(self.server, ctx, self.set_status)
        self.library_tab.refresh(force=True)
        self._on_select(self.library_tab.recording.value)

    def _on_select(self, recording_id: str) -> None:
        if self.library_tab is None or self.playback is None:
            return  # still building: the last step of _build_library selects
        if _exists(self, recording_id):
            self.select(recording_id)

    # -- keeping in step with REST -----------------------------------------------------------

    def _tick(self) -> None:
        last_sync = 0.0
        while not self._stop.wait(_SYNC_S):
            try:
                if self.learn_tab is not None:
                    self.learn_tab.flush()
                if time.monotonic() - last_sync > 1.0:
                    last_sync = time.monotonic()
                    self._sync()
            except Exception:  # the ticker must outlive a bad redraw
                traceback.print_exc()

    def _sync(self) -> None:
        if self.library_tab is not None:
            self.library_tab.refresh()
        if self.label_tab is not None:
            self.label_tab.sync()
        if self.models_tab is not None:
            self.models_tab.sync()
        if self.learn_tab is not None:
            self.learn_tab.sync()


def _exists(studio: Studio, recording_id: str) -> bool:
    assert studio.ctx is not None
    try:
        recordings.get(studio.ctx, recording_id)
    except NotFound:
        return False
    return True
