"""What the workbench adds to viser's browser client, and what a new tab gets late.

`install_client_script` sends ``client.js`` (see its header) into viser's message
buffer, so every tab runs it once on connecting.  Two heavy things would hold a new
tab's first paint back: plotly.js (several MB to parse) and the first frame of the
mission (software WebGL compiles every shader of it).  So `defer_plotly` keeps plotly.js
out of that buffer, the scene keeps the mission under a frame that is hidden there, and
`TabFinisher` sends one tab the library and shows it the mission once the tab has
painted its controls (``client.js`` then clicks a hidden button, `READY_LABEL`).
Figures that arrive before the library are queued by ``client.js`` and drawn when it
lands.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path
from typing import Any

from workbench._data import package_dir

log = logging.getLogger("workbench.app")

CLIENT_JS: Path = package_dir("static") / "client.js"
"""The script every tab runs (package data, see `workbench._data`)."""
READY_FALLBACK_S = 8.0
"""Finish a tab this long after it connected even if it never said it was ready, s."""


def client_script() -> str:
    """The source of ``client.js``."""
    return CLIENT_JS.read_text(encoding="utf-8")


def run_javascript(gui: Any, source: str) -> None:
    """Run ``source`` in the browser(s) of a viser GUI API (the server's: every tab, now and later).

    viser has no public call for this; it is the message viser itself uses to load
    plotly.js, and it is kept in the buffer replayed to tabs that connect later.
    """
    from viser import _messages

    gui._websock_interface.queue_message(_messages.RunJavascriptMessage(source=source))


def install_client_script(server: Any) -> None:
    """Send ``client.js`` to every tab (current and future) of ``server``."""
    run_javascript(server.gui, client_script())


def defer_plotly(server: Any) -> None:
    """Keep plotly.js out of the buffer every tab replays on connecting (see `TabFinisher`).

    Call before the first ``add_plotly`` on the server's GUI.
    """
    server.gui._setup_plotly_js = True  # viser sends the library once per GUI API; this one never


READY_LABEL = "workbench: tab ready"
"""A button ``client.js`` hides and clicks once the tab has painted its controls."""


class TabFinisher:
    """Sends each tab what it gets late (plotly.js, the mission), once per tab.

    Args:
        reveal: Scene node to show in the tab (hidden in what new tabs replay).
        fallback_s: Finish a tab this long after it connected even if it never said it
            was ready (``client.js`` blocked or broken).
    """

    def __init__(self, *, reveal: str | None = None, fallback_s: float = READY_FALLBACK_S) -> None:
        self.reveal = reveal
        self.fallback_s = float(fallback_s)
        self._done: set[int] = set()
        self._lock = threading.Lock()

    def connected(self, client: Any) -> None:
        """A tab connected: finish it after ``fallback_s`` unless it says it is ready first."""
        timer = threading.Timer(self.fallback_s, self.finish, args=(client,))
        timer.daemon = True
        timer.start()

    def disconnected(self, client: Any) -> None:
        """A tab closed: nothing more is sent to it (its fallback timer finds it done)."""
        with self._lock:
            self._done.add(client.client_id)

    def finish(self, client: Any) -> bool:
        """Show the tab the mission and send it plotly.js (once); True if this call did it."""
        with self._lock:
            if client.client_id in self._done:
                return False
            self._done.add(client.client_id)
        try:
            if self.reveal is not None:
                from viser import _messages

                # to this tab only: the server's own copy of the node stays hidden for new tabs
                client.gui._websock_interface.queue_message(_messages.SetSceneNodeVisibilityMessage(self.reveal,
                                                                                                     True))
            import plotly.graph_objects as go

            # a per-tab (hidden) plot makes viser send the library over that tab's connection
            client.gui.add_plotly(go.Figure(), visible=False)
            client.flush()
        except Exception as exc:  # the tab closed meanwhile
            log.debug("workbench: tab not finished: %s", exc)
        return True
