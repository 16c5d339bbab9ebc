"""Safe defaults: loopback binding, a bearer token off loopback, bounded request bodies."""

from __future__ import annotations

import ipaddress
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
                    raise BodyTooLarge
            return message

        try:
            await self.app(scope, limited, send)
        except BodyTooLarge:
            await self._refuse(send)

    async def _refuse(self, send: Send) -> None:
        body = f'{{"detail": "request body larger than {self.limit} bytes"}}'.encode()
        await send({"type": "http.response.start", "status": 413,
                    "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(body)).encode())]})
        await send({"type": "http.response.body", "body": body})


class BodyTooLarge(Exception):
    pass
