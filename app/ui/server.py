"""The viser teaching UI: every browser tab picks its world, drives it, toggles autonomy, watches it.

Each tab connected (viser's ``on_client_connect``, after :mod:`app.ui.guard` let it in) gets a
:class:`app.ui.tab.Tab` of its own, its panel and scene built on that client only: two tabs never
share a selection. One refresh thread redraws every tab; viser calls the controls' callbacks from its
own threads. Both only go through the worlds' owners (:mod:`app.ownership.owner`), never to a learner directly.
"""

from __future__ import annotations

import logging
import threading
import warnings
from typing import Any

import viser

from ..ownership.registry import Registry
from ..ownership.views import Views
from .guard import UIGuard, UnguardedUI
from .tab import Tab

log = logging.getLogger(__name__)
REFRESH_HZ = 20.0


def quiet_closed_connections() -> None:
    """Say nothing of a message queued for a tab that just closed (viser warns "Queued a ... on a closed
    connection"). The refresh thread draws each tab at :data:`REFRESH_HZ`; a tab whose page closes while
    it is drawn gets its last updates after its connection is gone, which viser drops (it says so: "it
    will never be delivered"). The tab is dropped at its disconnect, and no tab is drawn once it is known
    to be gone (:meth:`TeachingUI._loop`), but the close itself comes from the browser at any moment: a
    newcomer saw the warning at almost every close, as if something had failed."""
    warnings.filterwarnings("ignore", message=r"Queued a \w+ on a closed connection", category=UserWarning)


class TeachingUI:
    """The viser server and a :class:`app.ui.tab.Tab` per browser tab (see the module docstring)."""

    def __init__(self, registry: Registry, host: str, port: int, api_port: int = 8000, token: str | None = None,
                 origins: tuple[str, ...] = (), views: Views | None = None) -> None:
        self.registry = registry
        #: Which world each tab shows, told to the drive page in its frame (:mod:`app.ownership.views`).
        self.views = views if views is not None else Views()
        self.api_host = "127.0.0.1" if host in ("0.0.0.0", "::") else host
        self.api_port = api_port
        self.token = token
        quiet_closed_connections()
        self.server = viser.ViserServer(host=host, port=port, label="ALEX", verbose=False)
        try:  # at once: before any browser can connect
            self.guard = UIGuard(self.server, host=host, port=self.server.get_port(), api_port=api_port, token=token,
                                 origins=origins)
        except UnguardedUI:
            self.server.stop()
            raise
        #: Held while a tab is drawn or changes its world (viser's threads and the refresh thread).
        self.lock = threading.RLock()
        self.tabs: dict[Any, Tab] = {}
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)
        registry.on_change(self._worlds_changed)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, name="alex-ui", daemon=True)
        self._thread.start()

    def open_tab(self, gui: viser.GuiApi, scene: viser.SceneApi, camera: Any = None, key: Any = None) -> Tab:
        """A tab on these handles (a client's; the tests use the server's own, which every tab shares)."""
        tab = Tab(self, gui, scene, camera)
        tab.client_id = key if camera is not None else None
        with self.lock:
            self.tabs[key if key is not None else id(tab)] = tab
        return tab

    def _connect(self, client: viser.ClientHandle) -> None:
        if client.client_id not in self.guard.accepted:  # a refused connection gets no panel
            return
        try:
            self.open_tab(client.gui, client.scene, client.camera, key=client.client_id)
        except Exception:  # a tab that cannot be built must not take the UI down; say why
            log.exception("could not build the panel of viser client %s", client.client_id)

    def _disconnect(self, client: viser.ClientHandle) -> None:
        with self.lock:
            tab = self.tabs.pop(client.client_id, None)
        if tab is not None:
            tab.close()

    def _worlds_changed(self) -> None:
        with self.lock:
            tabs = list(self.tabs.values())
        for tab in tabs:
            tab.refresh_worlds()

    def _loop(self) -> None:
        while not self._stop.wait(1.0 / REFRESH_HZ):
            with self.lock:
                # A client gone before its panel was built (its disconnect came first) leaves no tab behind.
                connected = self.server.get_clients()
                for key in [k for k, t in self.tabs.items() if t.client_id is not None and k not in connected]:
                    self.tabs.pop(key).close()
                tabs = list(self.tabs.values())
            for tab in tabs:
                if tab.client_id is not None and tab.client_id not in self.server.get_clients():
                    continue  # gone since (its disconnect drops it): drawing it would be for nobody
                try:
                    tab.refresh()
                except Exception:  # never let the refresh thread die; say what went wrong
                    log.exception("could not draw world %s", tab.selected)
                    tab.kind = None

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2)
        with self.lock:
            for tab in self.tabs.values():
                tab.heavy.close()  # its panels' thread: nothing more is drawn for a server that stops
        self.server.stop()
