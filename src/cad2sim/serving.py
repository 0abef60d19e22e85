"""The viewer's web server: a checked address, and a scene only for the page cad2sim printed.

viser serves the scene to any websocket that connects.  Any web site the user visits while the
viewer runs could open one (browsers allow cross-origin websockets) and read the model, and on a
shared machine so could any other user.  So, as Jupyter does, the printed URL carries a secret
token, and a websocket is closed before anything is sent unless it asks for that token and, when
a browser opened it, comes from the page's own origin (``Origin`` matching ``Host``, which also
defeats DNS rebinding).  viser's share button (a public tunnel) is removed.  The address is
checked before viser starts: viser retries ports silently, forever, on an address that is not
this machine's.
"""

from __future__ import annotations

import contextlib
import io
import ipaddress
import secrets
import socket
import warnings
from typing import Any
from urllib.parse import urlsplit

from cad2sim.ground.errors import Cad2SimError, Cad2SimWarning
from cad2sim.ground.text import inert

INSTALL = "pip install 'cad2sim[view]'"
LOOPBACK = ("127.0.0.1", "localhost", "::1")


class ExposedWarning(Cad2SimWarning):
    """The viewer listens on an address other machines can reach."""


def serve(host: str, port: int) -> tuple[Any, str]:
    """A viser server on ``host:port`` (the next free port when it is taken) that only serves
    websockets carrying its token from its own page, and the URL of that page.

    Raises:
        Cad2SimError: viser is missing, the port is not 0-65535, or the host is not an address
            of this machine.
    """
    _check_address(host, port)
    try:
        import viser
    except ImportError:
        raise Cad2SimError(f"the viewer needs viser: {INSTALL}") from None
    if not _is_loopback(host):
        warnings.warn(
            f"the viewer listens on {inert(host)}: every machine that can reach this one can "
            f"load its page; the model is sent only to a browser that has the printed URL "
            f"(its token), but over plain HTTP, readable on the network",
            ExposedWarning,
            stacklevel=2,
        )
    token = secrets.token_urlsafe(24)
    with contextlib.redirect_stdout(io.StringIO()):  # viser's own box shows URLs without token
        server = viser.ViserServer(host=host, port=port, verbose=False)
    _gate(server, token)
    # viser's share button opens a public tunnel to its own relay: the model would leave the
    # machine on one click, so the button is hidden and the request ignored
    server.gui.configure_theme(show_share_button=False)
    setattr(server, "request_share_url", lambda *args, **kwargs: None)  # noqa: B010
    shown = f"[{host}]" if ":" in host else host
    address = f"{shown}:{server.get_port()}"
    return server, f"http://{address}/?websocket=ws://{address}/{token}"


def allowed(path: str, origin: str | None, host_header: str | None, token: str) -> bool:
    """Whether a websocket request may have the scene: it names the token, and a browser's
    request comes from the page of the same host and port it connects to."""
    asked = urlsplit(path).path.strip("/").encode("utf-8", "surrogateescape")
    if not secrets.compare_digest(asked, token.encode()):
        return False
    if origin is None:  # not a browser (browsers always send Origin on websockets)
        return True
    parts = urlsplit(origin)
    return (
        parts.scheme in ("http", "https")
        and host_header is not None
        and (parts.netloc.lower() == host_header.lower())
    )


def _gate(server: Any, token: str) -> None:
    """Close every websocket :func:`allowed` refuses, before viser's own connect callbacks
    (which send the scene) run: the gate goes first in viser's callback list."""
    infra = server._websock_server  # viser has no public hook that runs before the scene

    async def gate(connection: Any) -> None:
        socket_ = infra._live_connections.get(connection.client_id)
        if socket_ is None:
            return
        request = socket_.request
        headers = request.headers if request is not None else {}
        path = request.path if request is not None else ""
        if not allowed(path, headers.get("Origin"), headers.get("Host"), token):
            await socket_.close(1008, "cad2sim: open the URL the viewer printed")

    infra._client_connect_cb.insert(0, gate)
    infra.disconnect_all_clients()  # any that connected before the gate: they come back to it


def _is_loopback(host: str) -> bool:
    if host in LOOPBACK:
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _check_address(host: str, port: int) -> None:
    """Refuse a port outside 0-65535 or a host this machine cannot listen on, in one line."""
    if not 0 <= port <= 65535:
        raise Cad2SimError(f"--port must be 0 to 65535 (0: any free port), found {port}")
    try:
        addresses = socket.getaddrinfo(host, 0, type=socket.SOCK_STREAM, flags=socket.AI_PASSIVE)
    except (socket.gaierror, UnicodeError) as error:
        raise Cad2SimError(f"--host {inert(host)}: not an address ({error})") from None
    family, kind, protocol, _, address = addresses[0]
    probe = socket.socket(family, kind, protocol)
    try:
        probe.bind(address)
    except OSError as error:
        raise Cad2SimError(
            f"--host {inert(host)}: cannot listen there ({error.strerror}); give an address "
            f"of this machine (127.0.0.1 for this machine only, 0.0.0.0 for every network)"
        ) from None
    finally:
        probe.close()
