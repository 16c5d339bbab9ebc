"""Who may use the viser UI: the API's rules (:mod:`app.api.security`) on viser's own WebSocket.

viser serves its page and its WebSocket on a port of its own, with no access control: a page of any
site could open that WebSocket, tick Autonomy, pause a world, set its speed and reset it; on a network
address, so could anyone. :class:`UIGuard` checks each connection the moment it is opened, before viser
sends it anything or reads anything from it:

- its ``Host`` must be one of this machine's names when the UI is on loopback (DNS rebinding);
- its ``Origin`` must be the UI's own page, the API's (the drive page), or one in ``ALEX_ORIGINS``;
  ``Origin: null`` is refused;
- with an access token, the WebSocket's URL must carry it (``?token=``): the UI is opened as
  ``http://HOST:8080/?websocket=ws://HOST:8080/?token=TOKEN`` (viser's client takes its WebSocket's URL
  from the ``websocket`` parameter).

A refused connection is closed (4403, or 4401 without the token) and every message it sent is dropped
unread: only connections the guard accepted reach the panel's callbacks.

viser offers no hook at that moment, so the guard uses two of its internals (its WebSocket server's
live connections and its dispatch of incoming messages; viser is pinned to the minor version they were
read from). If they are not where it expects them, the UI does not start (:class:`UnguardedUI`) rather
than let a connection in unchecked.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import Any
from urllib.parse import parse_qs, urlsplit

from ..api.security import LOCAL_NAMES, foreign_origin, hostname, is_loopback, normal_origin, own_origins, token_ok


def refusal(host: str, origin: str | None, path: str, *, loopback: bool, allowed: set[str],
            token: str | None) -> tuple[int, str] | None:
    """Why a WebSocket opened with these ``Host``, ``Origin`` and request path is refused, as
    ``(close code, reason)``; ``None``: it is served."""
    if loopback and hostname(host) not in LOCAL_NAMES:
        return 4403, "the UI only answers this machine (Host must be local)"
    if origin is not None and foreign_origin(origin, host, allowed):
        return 4403, "the UI is not served to pages of another site"
    given = parse_qs(urlsplit(path).query).get("token", [None])[0]
    if not token_ok(token, None, given):
        return 4401, "this server needs its access token: open the UI with ?websocket=ws://HOST:PORT/?token=..."
    return None


class UnguardedUI(RuntimeError):
    """This viser's internals are not where :class:`UIGuard` expects them: the UI would be open to all."""


class UIGuard:
    """Checks every connection to a :class:`viser.ViserServer` (see the module docstring)."""

    def __init__(self, server: Any, *, host: str, port: int, api_port: int, token: str | None,
                 origins: tuple[str, ...] = ()) -> None:
        self.token = token
        self.loopback = is_loopback(host)
        self.allowed = {normal_origin(o) for o in own_origins(host, port) | own_origins(host, api_port) | set(origins)}
        #: Client ids of the connections accepted (the others' messages are dropped).
        self.accepted: set[int] = set()
        self.refused: set[int] = set()
        self._ws = getattr(server, "_websock_server", None)
        live = getattr(self._ws, "_live_connections", None)
        dispatch = getattr(self._ws, "_handle_incoming_message", None)
        if not (isinstance(live, dict) and callable(dispatch) and hasattr(self._ws, "on_client_connect")):
            raise UnguardedUI("this viser's WebSocket server is not the one the UI guard knows (viser 1.1): the UI "
                              "would be open to any page; run the server with --no-ui, or install viser 1.1")
        self._ws.on_client_connect(self._check)
        self._ws.on_client_disconnect(self._gone)
        self._ws._handle_incoming_message = self._only_accepted(dispatch)

    async def _check(self, client: Any) -> None:
        """viser calls it on its event loop when a connection opens."""
        await self._decide(client.client_id)

    async def _decide(self, client_id: int) -> bool:
        """Whether the connection is let in, decided once: at its opening, or at its first message if
        that came first (a message dropped then was the client's first camera message, after which
        viser builds its panel: a tab that never got one)."""
        if client_id in self.accepted:
            return True
        if client_id in self.refused:
            return False
        connection = self._ws._live_connections.get(client_id)
        request = getattr(connection, "request", None)
        if request is None:
            return False  # never accepted: its messages are dropped
        why = refusal(request.headers.get("Host", ""), request.headers.get("Origin"), request.path,
                      loopback=self.loopback, allowed=self.allowed, token=self.token)
        if why is None:
            self.accepted.add(client_id)
            return True
        self.refused.add(client_id)
        await connection.close(*why)
        return False

    async def _gone(self, client: Any) -> None:
        self.accepted.discard(client.client_id)
        self.refused.discard(client.client_id)

    def _only_accepted(self, dispatch: Callable[..., Awaitable[None]]) -> Callable[..., Awaitable[None]]:
        async def handle(client_id: int, message: Any) -> None:
            if await self._decide(client_id):
                await dispatch(client_id, message)

        return handle
