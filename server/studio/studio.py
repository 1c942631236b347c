"""The studio: a viser server in the same process as the REST API.

The scene shows a MuJoCo model through :class:`MujocoScene`; the GUI has the tabs Library,
Label and Learn. viser runs on its own thread and port; it may move to the next free port when
the asked one is taken, so :attr:`Studio.port` is read back from the server.
"""

from __future__ import annotations

import threading

import mujoco
import viser

from core.sim.studio_arm import studio_arm_model
from server.studio.mujoco_scene import MujocoScene

__all__ = ["Studio", "TAB_NAMES"]

TAB_NAMES = ("Library", "Label", "Learn")


class Studio:
    """The viser studio.

    Args:
        host: interface to bind (viser binds all interfaces unless told otherwise).
        port: first port to try.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 8080) -> None:
        self.host = host
        self.requested_port = port
        self.server: viser.ViserServer | None = None
        self.scene: MujocoScene | None = None
        self.tabs: dict[str, viser.GuiTabHandle] = {}
        self._lock = threading.Lock()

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
        """Start viser, draw the default robot and build the GUI tabs."""
        self.server = viser.ViserServer(host=self.host, port=self.requested_port, verbose=False,
                                        label="Apprentice studio")
        self.server.scene.set_up_direction("+z")
        self.server.initial_camera.position = (1.1, -1.1, 1.0)
        self.server.initial_camera.look_at = (0.0, 0.0, 0.45)
        self.server.scene.add_light_hemisphere("/light", intensity=1.5)
        self.show_model(studio_arm_model())
        self._build_tabs()

    def stop(self) -> None:
        """Stop viser and release its port."""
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

    def _build_tabs(self) -> None:
        assert self.server is not None
        group = self.server.gui.add_tab_group()
        notes = {
            "Library": "Recordings of demonstrations appear here.",
            "Label": "Select a recording to label its action segments.",
            "Learn": "Start a learning run and watch its curve.",
        }
        for name in TAB_NAMES:
            tab = group.add_tab(name)
            with tab:
                self.server.gui.add_markdown(f"**{name}**\n\n{notes[name]}")
            self.tabs[name] = tab
