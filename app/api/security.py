"""Safe defaults: loopback binding, a bearer token off loopback (on every route that reads or changes a world, a
learner or the record), known ``Host`` names, bounded request bodies, finite JSON numbers."""

from __future__ import annotations

import ipaddress
import json
import math
import re
import secrets
import socket
from typing import Any

from fastapi import HTTPException, Request, WebSocket
from starlette.concurrency import run_in_threadpool
from starlette.types import ASGIApp, Message, Receive, Scope, Send

#: Largest request body accepted, by the one route that needs megabytes: a learner snapshot's ``PUT`` (a
#: snapshot of several thousand agents fits).
MAX_BODY_BYTES = 8 * 1024 * 1024
#: Largest body of every other route: a world's creation, a step, a mode, a dataset's id take a few hundred
#: bytes. An 8 MiB body to ``POST /api/worlds`` took seconds of the event loop to be refused as it was parsed
#: and walked: now it is a 413 before it is read.
SMALL_BODY_BYTES = 64 * 1024
#: The routes whose body may take :data:`MAX_BODY_BYTES`: ``(method, path)``.
LARGE_BODIES = (("PUT", re.compile(r"/api/worlds/[^/]+/learners/[^/]+/snapshot")),)
#: A body longer than this is checked (and parsed, :func:`read_json_object`) in a worker thread: the
#: event loop serves every live stream and health meanwhile.
OFF_LOOP_BYTES = 64 * 1024


def is_loopback(host: str) -> bool:
    """Whether ``host`` only accepts connections from this machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def token_ok(expected: str | None, authorization: str | None, query_token: str | None = None) -> bool:
    """Whether ``Authorization: Bearer <token>`` (the scheme in any case, RFC 9110; the token exactly), or
    else ``query_token``, is the ``expected`` token; always, when the server has none."""
    if not expected:
        return True
    given = None
    scheme, _, credentials = (authorization or "").partition(" ")
    if scheme.lower() == "bearer" and credentials:
        given = credentials.strip()
    elif query_token:
        given = query_token
    return given is not None and secrets.compare_digest(given.encode(), expected.encode())


def require_token(request: Request) -> None:
    """Dependency of every mutating route: the bearer token, when the server has one."""
    expected = request.app.state.settings.token
    if not token_ok(expected, request.headers.get("authorization")):
        raise HTTPException(401, detail="this server needs its access token: send 'Authorization: Bearer <token>'",
                            headers={"WWW-Authenticate": "Bearer"})


def websocket_token_ok(ws: WebSocket) -> bool:
    """The WebSocket's token: the header, or ``?token=`` (browsers cannot set WebSocket headers)."""
    return token_ok(ws.app.state.settings.token, ws.headers.get("authorization"), ws.query_params.get("token"))


class BodyLimit:
    """ASGI middleware: refuse a request body larger than its route takes with 413, before reading it all:
    ``limit`` bytes for the routes of :data:`LARGE_BODIES`, ``small`` (at most ``limit``) for every other."""

    def __init__(self, app: ASGIApp, limit: int = MAX_BODY_BYTES, small: int = SMALL_BODY_BYTES) -> None:
        self.app = app
        self.limit = limit
        self.small = min(small, limit)

    def bound(self, scope: Scope) -> int:
        """The largest body the request's route takes."""
        method, path = scope.get("method", ""), scope.get("path", "")
        large = any(method == m and pattern.fullmatch(path) for m, pattern in LARGE_BODIES)
        return self.limit if large else self.small

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        limit = self.bound(scope)
        declared = dict(scope.get("headers") or []).get(b"content-length")
        if declared is not None and (not declared.isdigit() or int(declared) > limit):
            await self._refuse(send, limit)
            return
        seen = 0

        async def limited() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > limit:
                    raise BodyTooLarge(limit)
            return message

        try:
            await self.app(scope, limited, send)
        except BodyTooLarge:  # read outside a route (a route's body reading answers the HTTPException itself)
            await self._refuse(send, limit)

    async def _refuse(self, send: Send, limit: int) -> None:
        body = f'{{"detail": "request body larger than {limit} bytes, the most this route takes"}}'.encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})


class BodyTooLarge(HTTPException):
    """A body past the limit, found while it is read (a chunked body declares no length).

    An ``HTTPException``: FastAPI turns any other error raised while it reads a route's body into a 400,
    but lets this one through to its 413 answer.
    """

    def __init__(self, limit: int) -> None:
        super().__init__(413, detail=f"request body larger than {limit} bytes")


class FiniteJSON:
    """ASGI middleware: refuse with 422 a JSON body that holds ``NaN``, ``Infinity`` or a number beyond the
    doubles (``1e309``).

    JSON has no such numbers (the last is one, but Python reads it as infinity), yet Python's parser
    (FastAPI's) reads them, and a body typed ``Any`` (a learner
    snapshot) would let them in: a learner holding one serves ``null`` in its place. The body is read whole
    (under :class:`BodyLimit`, which goes outside this one) and handed on unchanged; a body that is not JSON
    at all is left to the route to refuse.
    """

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        chunks = []
        while True:
            message = await receive()
            if message["type"] != "http.request":  # the client went away: let the app see it
                await self.app(scope, _replay([message], receive), send)
                return
            chunks.append(message.get("body", b""))
            if not message.get("more_body", False):
                break
        body = b"".join(chunks)
        # A large body (a snapshot) is read in a worker thread: the loop goes on serving the others.
        constant = _non_finite(body) if len(body) <= OFF_LOOP_BYTES else await run_in_threadpool(_non_finite, body)
        if constant is not None:
            detail = json.dumps({"detail": f"body: not valid JSON ({constant})"}).encode()
            await send({"type": "http.response.start", "status": 422,
                        "headers": [(b"content-type", b"application/json"),
                                    (b"content-length", str(len(detail)).encode())]})
            await send({"type": "http.response.body", "body": detail})
            return
        await self.app(scope, _replay([{"type": "http.request", "body": body, "more_body": False}], receive), send)


def _replay(messages: list[Message], receive: Receive) -> Receive:
    async def replayed() -> Message:
        return messages.pop(0) if messages else await receive()

    return replayed


class _NonFinite(str):
    """What the parser read in place of a number that is not finite: why, to be reported with where."""


def _constant(text: str) -> _NonFinite:
    return _NonFinite(f"{text} is not a JSON number")


def _finite_float(text: str) -> float | _NonFinite:
    value = float(text)
    if not math.isfinite(value):  # 1e309: a JSON number, but Python reads it as infinity
        return _NonFinite(f"{text[:40]} is beyond the largest double")
    return value


#: What a body must hold for a number in it to be non-finite once read: a constant, or an exponent of three
#: digits or more (the largest double is about 1.8e308; a literal of more than 308 digits needs one too).
_SUSPECT = re.compile(rb"NaN|Infinity|[eE][+-]?0*\d{3}|\d{309}")


def _non_finite(body: bytes) -> str | None:
    """Where and why a JSON ``body`` holds a number that is not finite (``NaN``, ``Infinity``,
    ``-Infinity``, or a literal beyond the doubles such as ``1e309``): ``"at tutor.right (-1e400 is beyond
    the largest double)"``; ``None``: nothing of the kind, or not JSON."""
    if not body or not _SUSPECT.search(body):
        return None
    try:
        doc = json.loads(body, parse_constant=_constant, parse_float=_finite_float)
    except (ValueError, RecursionError):
        return None
    todo: list[tuple[str, Any]] = [("", doc)]  # depth first, in document order, without recursion
    while todo:
        where, node = todo.pop()
        if isinstance(node, _NonFinite):
            return f"at {where or 'the top'} ({node})"
        if isinstance(node, dict):
            todo.extend((f"{where}.{k}" if where else str(k), v) for k, v in reversed(node.items()))
        elif isinstance(node, list):
            todo.extend((f"{where}.{i}" if where else str(i), v) for i, v in reversed(list(enumerate(node))))
    return None


def read_json_object(body: bytes) -> dict[str, Any]:
    """A request body that must be a JSON object, parsed (in a worker thread for a large one: the caller's
    :func:`run_in_threadpool`); ``HTTPException`` 422 saying what is wrong, as the routes' own validation does."""
    try:
        doc = json.loads(body)
    except UnicodeDecodeError:
        raise HTTPException(422, detail="body: not valid JSON (not UTF-8 text)") from None
    except RecursionError:
        raise HTTPException(422, detail="body: not valid JSON (nested too deeply)") from None
    except json.JSONDecodeError as e:
        raise HTTPException(422, detail=f"body: not valid JSON ({e.msg} at character {e.pos})") from None
    if not isinstance(doc, dict):
        raise HTTPException(422, detail=f"body: Input should be a valid dictionary, not {type(doc).__name__}")
    return doc


class TokenGate:
    """ASGI middleware: with a token, a request to ``/api/`` without it is refused (401) before its body is read.

    Every route that reads or changes a world, a learner or the record needs it: the learners' snapshots
    are the trained models, and the record is every demonstration. Open without it: ``GET /api/health``
    (for a load balancer or a supervisor), and the pages (``/``, ``/static``, ``/docs``), which hold nothing
    of a world; a CORS preflight (``OPTIONS``, which browsers send without credentials) is answered outside
    this gate. The WebSocket checks the same token itself (it can be given as ``?token=``, which browsers
    need). The routes' own :func:`require_token` dependency stays on every change as a second check.
    """

    OPEN = {"/api/health"}

    def __init__(self, app: ASGIApp, token: str | None) -> None:
        self.app = app
        self.token = token

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if (self.token and scope["type"] == "http" and scope.get("path", "").startswith("/api/")
                and scope.get("path") not in self.OPEN):
            if not token_ok(self.token, _header(scope, b"authorization")):
                body = b'{"detail": "this server needs its access token: send \'Authorization: Bearer <token>\'"}'
                await send({"type": "http.response.start", "status": 401,
                            "headers": [(b"content-type", b"application/json"), (b"www-authenticate", b"Bearer"),
                                        (b"content-length", str(len(body)).encode())]})
                await send({"type": "http.response.body", "body": body})
                return
        await self.app(scope, receive, send)


LOCAL_NAMES = {"localhost", "127.0.0.1", "::1", "[::1]", "testserver"}  # testserver: Starlette's TestClient


def hostname(value: str) -> str:
    """``host[:port]`` or ``scheme://host[:port]`` to ``host``, lower case."""
    v = value.lower().split("://", 1)[-1].split("/", 1)[0]
    if v.startswith("["):
        return v.split("]", 1)[0] + "]"
    return v.rsplit(":", 1)[0] if v.count(":") == 1 else v


class LocalOnly:
    """ASGI middleware for a server bound to loopback: only this machine's names.

    A loopback server needs no token, so a request whose ``Host`` is some other name must not reach it
    (DNS rebinding: a web page that made its own name point at 127.0.0.1). It is refused with 403.
    Which pages may send requests is :class:`OriginGuard`'s.
    """

    def __init__(self, app: ASGIApp, names: set[str] | None = None) -> None:
        self.app = app
        self.names = LOCAL_NAMES | (names or set())

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] in ("http", "websocket"):
            host = hostname(_header(scope, b"host"))
            if host and host not in self.names:
                await _forbid(scope, send, "this server only answers this machine (Host must be local)")
                return
        await self.app(scope, receive, send)


def is_ip_address(name: str) -> bool:
    """Whether a ``Host`` name (as :func:`hostname` gives it) is an IP address literal."""
    try:
        ipaddress.ip_address(name.strip("[]"))
    except ValueError:
        return False
    return True


def wildcard(host: str) -> bool:
    """Whether a bind address is every address of the machine (``0.0.0.0``, ``::``)."""
    return is_ip_address(host) and ipaddress.ip_address(host.strip("[]")).is_unspecified


class KnownHosts:
    """ASGI middleware for a server bound beyond loopback: a request is served only under a name the server
    was told it has, else 421 (Misdirected Request; a WebSocket: closed with 4421).

    The names: those in ``ALEX_HOSTS`` (``names``), the bound address, this machine's own names
    (``localhost``, its host name) and, bound to every address (``0.0.0.0``, ``::``), any IP address: a
    client that reaches the server by one of its addresses names it so, while DNS rebinding (a web page
    that made its own name point at the server, to read the trained models through its visitors'
    browsers) always sends the attacker's name. The token is required as well (:class:`TokenGate`); this
    check does not rely on it.
    """

    def __init__(self, app: ASGIApp, bound: str, names: set[str] | None = None) -> None:
        self.app = app
        self.any_address = wildcard(bound)
        self.names = LOCAL_NAMES | {hostname(n) for n in (names or set())} | {socket.gethostname().lower()}
        if not self.any_address:
            self.names |= {hostname(bound), f"[{bound.lower()}]" if ":" in bound else bound.lower()}

    def known(self, host: str) -> bool:
        name = hostname(host)
        return not name or name in self.names or (self.any_address and is_ip_address(name))

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] in ("http", "websocket"):
            host = _header(scope, b"host")
            if not self.known(host):
                detail = (f"this server is not {hostname(host)[:100]!r}: it answers only under the names it was "
                          "given (ALEX_HOSTS) or its own address")
                await _refuse(scope, send, 421, detail)
                return
        await self.app(scope, receive, send)


def own_origins(host: str, port: int) -> set[str]:
    """The origins of the server's own pages (the drive page, and the UI's frame of it) at ``host:port``:
    on loopback under every local name."""
    names = {host} | ({"localhost", "127.0.0.1", "[::1]"} if is_loopback(host) else set())
    return {f"http://{n if ':' not in n or n.startswith('[') else f'[{n}]'}:{port}" for n in names}


class OriginGuard:
    """ASGI middleware: a request or WebSocket sent by a web page is served only if the page is allowed.

    Browsers name the page behind every cross-site request and every WebSocket in ``Origin``; scripts and
    other programs send none and are not concerned. Allowed: the origins in ``allowed`` (the server's own,
    :func:`own_origins`, and any the deployment adds with ``ALEX_ORIGINS``) and the page's own server
    (``Origin`` naming the ``Host`` it was sent to). ``Origin: null`` (a sandboxed frame, a ``file:``
    page, a redirect across sites) names no page and is refused: on any site, a sandboxed frame could
    otherwise open the WebSocket, read the live state and drive a world. Refused with 403 (a WebSocket:
    closed with 4403), on every route, reading ones too.
    """

    def __init__(self, app: ASGIApp, allowed: set[str]) -> None:
        self.app = app
        self.allowed = {normal_origin(o) for o in allowed}

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] in ("http", "websocket"):
            raw = _header(scope, b"origin")
            if raw:
                secure = scope.get("scheme") in ("https", "wss")
                if foreign_origin(raw, _header(scope, b"host"), self.allowed, secure=secure):
                    await _forbid(scope, send, f"requests from the page at {raw[:100]!r} are not allowed here "
                                               "(its Origin is not the server's own nor in ALEX_ORIGINS)")
                    return
        await self.app(scope, receive, send)


def normal_origin(value: str) -> str:
    """An origin compared as browsers write it: lower case, no trailing slash, no default port."""
    v = value.strip().lower().rstrip("/")
    for scheme, port in (("http://", ":80"), ("https://", ":443")):
        if v.startswith(scheme) and v.endswith(port):
            v = v[: -len(port)]
    return v


def foreign_origin(origin: str, host: str, allowed: set[str], secure: bool = False) -> bool:
    """Whether a page at ``origin`` must be refused by a server reached as ``host``: ``null``, or neither in
    ``allowed`` (normalised, :func:`normal_origin`) nor the server itself (the rule of :class:`OriginGuard`,
    and of the viser UI's guard)."""
    o = normal_origin(origin)
    own = normal_origin(("https://" if secure else "http://") + host)
    return o == "null" or (o not in allowed and o != own)


def _header(scope: Scope, name: bytes) -> str:
    for k, v in scope.get("headers") or []:
        if k == name:
            return v.decode("latin-1")
    return ""


async def _forbid(scope: Scope, send: Send, detail: str) -> None:
    await _refuse(scope, send, 403, detail)


#: Bytes a WebSocket close frame's reason may take (RFC 6455: a control frame's 125 bytes, less the code's 2).
CLOSE_REASON_BYTES = 123


def close_reason(text: str) -> str:
    """``text`` cut to fit a close frame (:data:`CLOSE_REASON_BYTES` of UTF-8, an ellipsis where it was cut):
    a reason that names what a client sent (a world's id, a view's) is as long as the client makes it, and
    a frame past the bound failed the close (1006) with a stack trace in the log for every connection."""
    data = text.encode("utf-8", "replace")
    if len(data) <= CLOSE_REASON_BYTES:
        return text
    return data[:CLOSE_REASON_BYTES - 3].decode("utf-8", "ignore") + "..."


async def _refuse(scope: Scope, send: Send, status: int, detail: str) -> None:
    """An HTTP ``status`` with a JSON ``detail``; a WebSocket is closed with ``4000 + status`` instead."""
    if scope["type"] == "websocket":
        await send({"type": "websocket.close", "code": 4000 + status, "reason": close_reason(detail)})
        return
    body = json.dumps({"detail": detail}).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
    await send({"type": "http.response.body", "body": body})
