"""Safe defaults: loopback binding, a bearer token off loopback, bounded request bodies, finite JSON numbers."""

from __future__ import annotations

import ipaddress
import json
import secrets

from fastapi import HTTPException, Request, WebSocket
from starlette.types import ASGIApp, Message, Receive, Scope, Send

#: Largest request body accepted (a learner snapshot of several thousand agents fits).
MAX_BODY_BYTES = 8 * 1024 * 1024


def is_loopback(host: str) -> bool:
    """Whether ``host`` only accepts connections from this machine."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def token_ok(expected: str | None, authorization: str | None, query_token: str | None = None) -> bool:
    if not expected:
        return True
    given = None
    if authorization and authorization.startswith("Bearer "):
        given = authorization[len("Bearer "):]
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
    """ASGI middleware: refuse a request body larger than ``limit`` bytes with 413, before reading it all."""

    def __init__(self, app: ASGIApp, limit: int = MAX_BODY_BYTES) -> None:
        self.app = app
        self.limit = limit

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        declared = dict(scope.get("headers") or []).get(b"content-length")
        if declared is not None and (not declared.isdigit() or int(declared) > self.limit):
            await self._refuse(send)
            return
        seen = 0

        async def limited() -> Message:
            nonlocal seen
            message = await receive()
            if message["type"] == "http.request":
                seen += len(message.get("body", b""))
                if seen > self.limit:
                    raise BodyTooLarge(self.limit)
            return message

        try:
            await self.app(scope, limited, send)
        except BodyTooLarge:  # read outside a route (a route's body reading answers the HTTPException itself)
            await self._refuse(send)

    async def _refuse(self, send: Send) -> None:
        body = f'{{"detail": "request body larger than {self.limit} bytes"}}'.encode()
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
    """ASGI middleware: refuse with 422 a JSON body that holds ``NaN`` or ``Infinity``.

    JSON has no such numbers, but Python's parser (FastAPI's) reads them, and a body typed ``Any`` (a learner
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
        constant = _non_finite_constant(body)
        if constant is not None:
            detail = json.dumps({"detail": f"body: not valid JSON ({constant} is not a JSON number)"}).encode()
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


class _NonFinite(Exception):
    pass


def _raise_non_finite(constant: str) -> float:
    raise _NonFinite(constant)


def _non_finite_constant(body: bytes) -> str | None:
    """The first ``NaN``, ``Infinity`` or ``-Infinity`` of a JSON ``body`` (``None``: none, or not JSON)."""
    if not body or not (b"NaN" in body or b"Infinity" in body):
        return None
    try:
        json.loads(body, parse_constant=_raise_non_finite)
    except _NonFinite as e:
        return str(e)
    except (ValueError, RecursionError):
        return None
    return None


class TokenGate:
    """ASGI middleware: with a token, a mutating request without it is refused (401) before its body is read.

    (The routes' own :func:`require_token` dependency runs only after the body is parsed, so a bad body
    would otherwise answer 422 to someone who may not write at all.)
    """

    MUTATING = {"POST", "PUT", "PATCH", "DELETE"}

    def __init__(self, app: ASGIApp, token: str | None) -> None:
        self.app = app
        self.token = token

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if (self.token and scope["type"] == "http" and scope.get("method") in self.MUTATING
                and scope.get("path", "").startswith("/api/")):
            auth = dict(scope.get("headers") or []).get(b"authorization", b"").decode("latin-1")
            if not token_ok(self.token, auth):
                body = b'{"detail": "this server needs its access token: send \'Authorization: Bearer <token>\'"}'
                await send({"type": "http.response.start", "status": 401,
                            "headers": [(b"content-type", b"application/json"), (b"www-authenticate", b"Bearer"),
                                        (b"content-length", str(len(body)).encode())]})
                await send({"type": "http.response.body", "body": body})
                return
        await self.app(scope, receive, send)


LOCAL_NAMES = {"localhost", "127.0.0.1", "::1", "[::1]", "testserver"}  # testserver: Starlette's TestClient


def _hostname(value: str) -> str:
    """``host[:port]`` or ``scheme://host[:port]`` to ``host``, lower case."""
    v = value.lower().split("://", 1)[-1].split("/", 1)[0]
    if v.startswith("["):
        return v.split("]", 1)[0] + "]"
    return v.rsplit(":", 1)[0] if v.count(":") == 1 else v


class LocalOnly:
    """ASGI middleware for a server bound to loopback: only this machine's names, only its pages.

    A loopback server needs no token, so two things must not reach it: a request whose ``Host`` is some
    other name (DNS rebinding: a web page that made its own name point at 127.0.0.1) and a mutating
    request or a WebSocket sent by a page of another site (``Origin``). Both are refused with 403.
    """

    MUTATING = {"POST", "PUT", "PATCH", "DELETE"}

    def __init__(self, app: ASGIApp, names: set[str] | None = None) -> None:
        self.app = app
        self.names = LOCAL_NAMES | (names or set())

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] in ("http", "websocket"):
            headers = dict(scope.get("headers") or [])
            host = _hostname(headers.get(b"host", b"").decode("latin-1"))
            origin = headers.get(b"origin", b"").decode("latin-1")
            checks_origin = scope["type"] == "websocket" or scope.get("method") in self.MUTATING
            if (host and host not in self.names) or (checks_origin and origin and origin != "null"
                                                        and _hostname(origin) not in self.names):
                if scope["type"] == "websocket":
                    await send({"type": "websocket.close", "code": 4403, "reason": "only this machine's pages"})
                    return
                body = b'{"detail": "this server only answers this machine (Host and Origin must be local)"}'
                await send({"type": "http.response.start", "status": 403,
                            "headers": [(b"content-type", b"application/json"),
                                        (b"content-length", str(len(body)).encode())]})
                await send({"type": "http.response.body", "body": body})
                return
        await self.app(scope, receive, send)
