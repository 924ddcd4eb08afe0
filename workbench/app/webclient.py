"""What the workbench adds to viser's browser client, and what a new tab gets late.

`install_client_script` sends ``client.js`` (see its header) into viser's message
buffer, so every tab runs it once on connecting.  Two heavy things would hold a new
tab's first paint back: plotly.js (several MB to parse) and the first frame of the
mission (software WebGL compiles every shader of it).  So `defer_plotly` keeps plotly.js
out of that buffer, the scene keeps the mission under a frame that is hidden there, and
`finish_tab` sends one tab the library and shows it the mission once the tab has shown
its controls (it reports its camera after its first frame).  Figures that arrive
before the library are queued by ``client.js`` and drawn when it lands.
"""

from __future__ import annotations

import logging
import threading
from pathlib import Path
from typing import Any

log = logging.getLogger("workbench.app")

CLIENT_JS = Path(__file__).resolve().parent / "client.js"
PLOTLY_FALLBACK_S = 4.0
"""Send plotly.js this long after a tab connected even if it never reported its camera, s."""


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
    """Keep plotly.js out of the buffer every tab replays on connecting (see `finish_tab`).

    Call before the first ``add_plotly`` on the server's GUI.
    """
    server.gui._setup_plotly_js = True  # viser sends the library once per GUI API; this one never


def finish_tab(client: Any, *, reveal: str | None = None, fallback_s: float = PLOTLY_FALLBACK_S) -> threading.Event:
    """Send one tab plotly.js and show it the scene under ``reveal``, once it has drawn its
    first frame (or after ``fallback_s``).

    Returns:
        An event set once both were queued for that tab.
    """
    done = threading.Event()
    lock = threading.Lock()

    def send(_: Any = None) -> None:
        with lock:
            if done.is_set():
                return
            done.set()
        try:
            if reveal is not None:
                from viser import _messages

                # to this tab only: the server's own copy of the node stays hidden for new tabs
                client.gui._websock_interface.queue_message(_messages.SetSceneNodeVisibilityMessage(reveal, True))
            import plotly.graph_objects as go

            # a per-tab (hidden) plot makes viser send the library over that tab's connection
            client.gui.add_plotly(go.Figure(), visible=False)
            client.flush()
        except Exception as exc:  # the tab closed meanwhile
            log.debug("workbench: tab not finished: %s", exc)

    try:
        client.camera.on_update(send)
    except Exception as exc:
        log.debug("workbench: no camera callback: %s", exc)
    timer = threading.Timer(fallback_s, send)
    timer.daemon = True
    timer.start()
    return done
