"""Who may open the workbench's websocket: an ``Origin`` check in the opening handshake.

A browser lets any web page open a websocket to any address, including the loopback
server the user runs, and then sends the page's own ``Origin`` header.  Without a
check, a page the user merely visits could drive the workbench (cross-site websocket
hijacking).  So the handshake is refused with HTTP 403, before any message flows, unless:

* the request carries no ``Origin`` at all: not a browser (a browser always sends one
  on a websocket handshake), so no web page is behind it; or
* the ``Origin`` is the page viser itself served, ``scheme://host:port`` equal to the
  request's ``Host``, *and* that host is an IP literal or ``localhost`` — names that
  DNS rebinding cannot point at this machine from another site; or
* the ``Origin`` is on the allow-list given by the user (``--allow-origin URL``, ``*``
  for any), for deliberate remote use under a DNS name.

viser (1.1) offers no hook for the handshake, so `install_origin_check` wraps the
``process_request`` of the websockets server viser runs, found from viser's serving
task.  If that server cannot be found (a viser whose internals moved), it raises:
serving without the check is never the fallback.
"""

from __future__ import annotations

import asyncio
import http
import ipaddress
import logging
import threading
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any
from urllib.parse import urlsplit

from websockets.asyncio.server import Server as WebsocketsServer

from workbench.errors import ParameterError, WorkbenchError, clip

if TYPE_CHECKING:
    import viser

log = logging.getLogger("workbench.app")

ANY_ORIGIN = "*"
_DEFAULT_PORTS = {"http": 80, "https": 443}
REFUSED_BODY = "workbench: websocket refused: this page's Origin is not allowed (see workbench serve --allow-origin)\n"


class OriginCheckError(WorkbenchError):
    """The Origin check could not be put in front of viser's websocket."""


def normalise_origin(text: str, *, name: str = "--allow-origin") -> str:
    """``scheme://host[:port]`` in canonical form (lower case, default port dropped).

    Args:
        text: An origin such as ``http://ws.example:8080`` (no path, query or user).
        name: The option named in the error.

    Raises:
        ParameterError: ``text`` is not an http(s) origin.
    """
    allowed = "an origin scheme://host[:port] with scheme http or https (no path), or *"
    try:
        parts = urlsplit(str(text).strip())
        port = parts.port
    except ValueError:
        raise ParameterError(name, text, allowed) from None
    if (parts.scheme not in _DEFAULT_PORTS or not parts.hostname or parts.path not in ("", "/")
            or parts.query or parts.fragment or parts.username is not None or parts.password is not None):
        raise ParameterError(name, text, allowed)
    host = parts.hostname.lower()
    if ":" in host:
        host = f"[{host}]"
    shown_port = "" if port in (None, _DEFAULT_PORTS[parts.scheme]) else f":{port}"
    return f"{parts.scheme}://{host}{shown_port}"


def _rebinding_proof(host: str) -> bool:
    """Whether ``host`` (no brackets) cannot be re-pointed by another site's DNS."""
    if host == "localhost":
        return True
    try:
        ipaddress.ip_address(host)
    except ValueError:
        return False
    return True


@dataclass(frozen=True)
class OriginPolicy:
    """Which browser origins may open the websocket (see the module docstring).

    Attributes:
        allowed: Extra origins, canonical (`normalise_origin`).
        any_origin: Accept every origin (``--allow-origin '*'``).
    """

    allowed: tuple[str, ...] = ()
    any_origin: bool = False

    @classmethod
    def from_options(cls, origins: Iterable[str] = ()) -> "OriginPolicy":
        """A policy from ``--allow-origin`` values (validated; ``*`` allows any)."""
        allowed: list[str] = []
        any_origin = False
        for o in origins:
            if str(o).strip() == ANY_ORIGIN:
                any_origin = True
            else:
                allowed.append(normalise_origin(o))
        return cls(allowed=tuple(dict.fromkeys(allowed)), any_origin=any_origin)

    def allows(self, origin: str | None, host: str | None) -> bool:
        """Whether a handshake with these ``Origin`` and ``Host`` headers may proceed."""
        if origin is None:
            return True  # not a browser: no web page can be behind it
        if self.any_origin:
            return True
        try:
            canon = normalise_origin(origin, name="Origin")
        except ParameterError:
            return False  # "null" (sandboxed frames, file://) and anything malformed
        if canon in self.allowed:
            return True
        if not host:
            return False
        scheme = canon.split("://", 1)[0]
        try:
            served = normalise_origin(f"{scheme}://{host}", name="Host")
        except ParameterError:
            return False
        hostname = urlsplit(served).hostname or ""
        return canon == served and _rebinding_proof(hostname)


def _find_websockets_server(server: "viser.ViserServer", timeout: float) -> WebsocketsServer:
    """The websockets `Server` behind a running viser server (from its serving task)."""
    ws = server._websock_server  # viser's own transport; no public accessor exists
    loop = getattr(ws, "_background_event_loop", None)
    port = server.get_port()
    if loop is None:
        raise OriginCheckError("viser's event loop is not running")

    async def find() -> WebsocketsServer | None:
        for task in asyncio.all_tasks():
            coro: Any = task.get_coro()
            while coro is not None:  # the task's coroutine and whatever it awaits
                frame = getattr(coro, "cr_frame", None)
                for value in (frame.f_locals.values() if frame is not None else ()):
                    if isinstance(value, WebsocketsServer) and any(
                        s.getsockname()[1] == port for s in (value.sockets or ())
                    ):
                        return value
                coro = getattr(coro, "cr_await", None)
        return None

    found = asyncio.run_coroutine_threadsafe(find(), loop).result(timeout)
    if found is None:
        raise OriginCheckError("the websockets server inside viser was not found")
    return found


def install_origin_check(
    server: "viser.ViserServer",
    policy: OriginPolicy,
    *,
    on_refused: Callable[[str], None] | None = None,
    timeout: float = 5.0,
) -> None:
    """Refuse websocket handshakes whose ``Origin`` ``policy`` does not allow (HTTP 403).

    Connections opened before the check was installed are closed when not allowed.

    Args:
        server: A started viser server.
        policy: Which origins may connect.
        on_refused: Called with the (clipped) origin of each refused handshake.
        timeout: How long to wait for viser's event loop, s.

    Raises:
        OriginCheckError: The check could not be installed (do not serve then).
    """
    try:
        ws_server = _find_websockets_server(server, timeout)
    except OriginCheckError:
        raise
    except Exception as exc:  # a timeout, or internals that moved
        raise OriginCheckError(f"{type(exc).__name__}: {exc}") from None
    inner = ws_server.process_request
    lock = threading.Lock()

    def process_request(connection: Any, request: Any) -> Any:
        headers = request.headers
        if "websocket" in ",".join(headers.get_all("Upgrade")).lower():
            origins, hosts = headers.get_all("Origin"), headers.get_all("Host")
            origin = origins[0] if origins else None
            # a repeated header is ambiguous (which one would a proxy or viser read?): refuse
            if len(origins) > 1 or len(hosts) > 1 or not policy.allows(origin, hosts[0] if hosts else None):
                if on_refused is not None:
                    with lock:
                        on_refused(clip(str(origin)))
                return connection.respond(http.HTTPStatus.FORBIDDEN, REFUSED_BODY)
        return inner(connection, request) if inner is not None else None

    ws_server.process_request = process_request
    ws = server._websock_server
    loop = ws._background_event_loop
    if loop is None:  # pragma: no cover - found above, so it runs
        return
    for conn in tuple(getattr(ws, "_live_connections", {}).values()):
        req = getattr(conn, "request", None)
        if req is None:
            continue
        origins, hosts = req.headers.get_all("Origin"), req.headers.get_all("Host")
        if len(origins) > 1 or len(hosts) > 1 or not policy.allows(
                origins[0] if origins else None, hosts[0] if hosts else None):
            asyncio.run_coroutine_threadsafe(conn.close(1008, "origin not allowed"), loop)
