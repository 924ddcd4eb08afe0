"""The browser workbench (viser): live 3-D planning and flight, `workbench serve`."""

from __future__ import annotations

import sys
import time
from pathlib import Path

__all__ = ["serve"]

_LOOPBACK = {"127.0.0.1", "localhost", "::1"}


def serve(*, preset: str | Path | None = None, host: str = "127.0.0.1", port: int = 8080) -> int:
    """Serve the workbench until Ctrl-C; returns the exit status.

    Args:
        preset: A preset file or shipped preset name (default: ``presets/default.toml``).
        host: Interface to bind; anything but loopback makes the workbench reachable
            from the network (a warning is printed).
        port: TCP port (the next free one is used when it is taken).
    """
    from workbench.app.server import Workbench

    if host not in _LOOPBACK:
        print(f"warning: serving on {host}: the workbench is reachable from the network, "
              "with no authentication", file=sys.stderr)
    print("Aerial Docking Workbench: warming up the simulator…", file=sys.stderr, flush=True)
    wb = Workbench(preset=preset, host=host, port=port)
    print(f"Aerial Docking Workbench: {wb.url}  (Ctrl-C stops)", flush=True)
    try:
        while True:
            time.sleep(0.5)
    except KeyboardInterrupt:
        print("\nstopping the workbench", file=sys.stderr)
    finally:
        wb.stop()
    return 0
