"""Where the workbench serves: the host and port checked before anything starts, and its URL.

viser retries the next port on any bind error, up to 1000 times, and never reports a
host it cannot bind or a port out of range: its server thread dies and the caller
waits forever.  `check_bind` finds those cases first, and the free port, so `serve`
can exit at once with one line instead.
"""

from __future__ import annotations

import errno
import ipaddress
import socket

from workbench.errors import ParameterError, clip

PORT_MAX = 65535


def is_loopback(host: str) -> bool:
    """Whether ``host`` is only reachable from this machine (127.0.0.0/8, ::1, localhost)."""
    h = host.strip().strip("[]").lower()
    if h == "localhost":
        return True
    try:
        return ipaddress.ip_address(h).is_loopback
    except ValueError:
        return False


def url_for(host: str, port: int) -> str:
    """The URL a browser on this machine opens for a server bound to ``host:port``.

    The wildcard addresses show loopback; IPv6 literals get their brackets.
    """
    h = host.strip().strip("[]")
    shown = {"0.0.0.0": "127.0.0.1", "": "127.0.0.1", "::": "::1"}.get(h, h)
    if ":" in shown:
        shown = f"[{shown}]"
    return f"http://{shown}:{port}"


def check_bind(host: str, port: int) -> int:
    """The port to serve on: ``port`` or, when it is taken, the next free one above it.

    Args:
        host: Interface address or name.
        port: TCP port in [0, 65535] (0: any free port).

    Raises:
        ParameterError: The port is out of range, the host does not resolve, or binding
            fails for another reason than the port being taken (no such interface,
            permission denied), or no port above ``port`` is free.
    """
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= PORT_MAX:
        raise ParameterError("--port", port, f"an integer in [0, {PORT_MAX}] (0: any free port)")
    try:
        infos = socket.getaddrinfo(host.strip("[]") or None, port, type=socket.SOCK_STREAM)
    except (socket.gaierror, UnicodeError, ValueError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise ParameterError("--host", host, f"an address or name of this machine ({clip(reason)})") from None
    family, _, _, _, addr = infos[0]
    for candidate in range(port, PORT_MAX + 1):
        with socket.socket(family, socket.SOCK_STREAM) as s:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server itself binds
            try:
                s.bind((addr[0], candidate, *addr[2:]))
            except OSError as exc:
                if exc.errno == errno.EADDRINUSE and candidate != 0:
                    continue
                raise ParameterError(
                    "--host/--port", f"{host}:{candidate}", f"bindable on this machine ({exc.strerror or exc})"
                ) from None
            return candidate
        if candidate == 0:
            break
    raise ParameterError("--port", port, f"a port with a free one at or above it (all up to {PORT_MAX} are taken)")
