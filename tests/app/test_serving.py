"""Slow and numerous clients (:mod:`app.api.serving`): a deadline for a request's head, a cap on connections below
the descriptor limit, and failures to accept said once a second.

The real ``alex-server`` runs in a process of its own whose descriptor limit the test sets (256); the test
opens 300 connections that each send part of a request's head and wait. Servers listen on 127.0.0.1 only;
every wait is bounded (a socket read with a timeout), and the server is always stopped.
"""

from __future__ import annotations

import logging
import os
import resource
import socket
import subprocess
import sys
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager
from pathlib import Path

import httpx
import pytest

from app.api.serving import FULL, TOO_SLOW, AcceptErrors, Connections, connection_cap

from tests.net import free_port, healthy, wait_until

ROOT = Path(__file__).resolve().parents[2]
FDS = 256
HALF_SENT = 300
HEAD = b"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Never-Finished: "


@contextmanager
def limited_server(tmp_path: Path, fds: int, **env: str) -> Iterator[tuple[str, Path]]:
    """``alex-server --no-ui`` with its descriptor limit set to ``fds`` (in its own process); yields its URL
    and its log."""
    port, log = free_port(), tmp_path / "server.log"

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_NOFILE, (fds, fds))

    environment = {**{k: v for k, v in os.environ.items() if k not in ("ALEX_TOKEN", "ALEX_DB")}, **env}
    with log.open("wb") as out:
        proc = subprocess.Popen([sys.executable, "-m", "app.main", "--host", "127.0.0.1", "--port", str(port),
                                 "--no-ui", "--db", str(tmp_path / "t.db")], cwd=ROOT, env=environment,
                                stdout=out, stderr=subprocess.STDOUT, preexec_fn=limit)
    url = f"http://127.0.0.1:{port}"
    try:
        assert wait_until(lambda: healthy(url) or proc.poll() is not None, timeout=30) and proc.poll() is None, \
            log.read_text(errors="replace")
        yield url, log
    finally:
        proc.kill()
        proc.wait(timeout=10)


def half_sent(port: int) -> socket.socket:
    s = socket.create_connection(("127.0.0.1", port), timeout=10)
    s.sendall(HEAD)
    return s


def answered(s: socket.socket, timeout: float = 15.0) -> bytes:
    """What the server sent before closing ``s`` (``b""``: closed without a word); waits at most ``timeout``."""
    s.settimeout(timeout)
    out = b""
    while chunk := s.recv(4096):
        out += chunk
    return out


def test_half_sent_requests_beyond_the_descriptor_limit_do_not_lock_the_server_out(tmp_path: Path) -> None:
    """300 connections that each sent part of a request's head, against a server limited to 256 descriptors:
    health timed out and the log said "out of system resource" thousands of times a second. Now the server
    holds its connections below the limit: past it, the one waiting longest for its request is closed (503)
    to let the newcomer in, so health answers; every half-sent request is answered 408 once its deadline
    (2 s here) has passed; and the log says it can accept no more at most once a second (here: not at all)."""
    with limited_server(tmp_path, FDS, ALEX_HEADER_TIMEOUT="2") as (url, log), ExitStack() as stack:
        port = int(url.rsplit(":", 1)[1])
        sockets = [stack.enter_context(half_sent(port)) for _ in range(HALF_SENT)]
        for _ in range(5):
            r = httpx.get(f"{url}/api/health", timeout=10)
            assert r.status_code == 200 and r.json() == {"status": "ok"}
        r = httpx.post(f"{url}/api/worlds", json={"kind": "mountain_car"}, timeout=10)
        assert r.status_code == 201, r.text
        answers = [answered(s) for s in sockets]
        cut = [a for a in answers if a.startswith(b"HTTP/1.1 503")]
        late = [a for a in answers if a.startswith(b"HTTP/1.1 408")]
        assert cut and late and len(cut) + len(late) == HALF_SENT, {a[:12] for a in answers}
        assert b"did not arrive in time" in late[0] and b"as many connections" in cut[0]
        text = log.read_text(errors="replace")
        assert text.count("out of system resource") + text.count("could not accept") <= 5, text[-2000:]
        assert "past their deadline" in text
        assert httpx.get(f"{url}/api/worlds/{r.json()['id']}", timeout=10).status_code == 200


def test_a_half_sent_request_is_answered_408_once_its_deadline_passes(tmp_path: Path) -> None:
    with limited_server(tmp_path, 1024, ALEX_HEADER_TIMEOUT="1") as (url, _):
        port = int(url.rsplit(":", 1)[1])
        with half_sent(port) as s:
            assert answered(s).startswith(b"HTTP/1.1 408 ")
        with socket.create_connection(("127.0.0.1", port), timeout=10) as s:  # one that sends nothing at all
            assert answered(s).startswith(b"HTTP/1.1 408 ")


class Fake:
    """A connection of the test: what it waits for is set by hand; ``answer`` is what it was closed with."""

    def __init__(self, what: str | None = "head") -> None:
        self.what = what
        self.answer: bytes | None = None

    def waits_for(self) -> str | None:
        return self.what

    def gone(self) -> bool:
        return self.answer is not None

    def close(self, response: bytes) -> None:
        self.answer = response


class Clock:
    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def test_the_connections_deadlines_and_cap_on_a_clock_of_the_tests_own() -> None:
    clock = Clock()
    conns = Connections(cap=3, header_timeout=10, body_timeout=60, clock=clock)

    def now_waits(c: Fake, what: str | None) -> None:
        c.what = what
        conns.update(c, what)

    slow, busy, body = Fake(), Fake(), Fake()
    for c in (slow, busy, body):
        conns.opened(c)
        clock.now += 1
    now_waits(busy, None)  # its head arrived: being answered
    now_waits(body, "body")  # its head arrived, its body is coming (from t = 3)
    clock.now = 9.5
    conns.sweep()
    assert slow.answer is None  # opened at 0: 10 s not yet past
    clock.now = 10.5
    conns.sweep()
    assert slow.answer == TOO_SLOW and busy.answer is None and body.answer is None
    newcomer, another = Fake(), Fake()
    conns.opened(newcomer)
    conns.opened(another)  # past the cap: the one waiting longest (the body, since 3) makes room
    assert body.answer == FULL and newcomer.answer is None and len(conns) == 3
    now_waits(newcomer, None)
    now_waits(another, None)
    refused = Fake()
    conns.opened(refused)  # nobody waits: the newcomer itself is refused
    assert refused.answer == FULL and busy.answer is None and len(conns) == 3
    clock.now = 1000
    conns.sweep()
    assert busy.answer is None  # being answered: no deadline


def test_the_cap_is_below_the_descriptor_limit() -> None:
    assert connection_cap(256) == 256 - 64 - 2 * 32 and connection_cap(1024) == 1024 - 256 - 2 * 128
    assert connection_cap() < resource.getrlimit(resource.RLIMIT_NOFILE)[0]


def test_failures_to_accept_are_said_once_a_second(caplog: pytest.LogCaptureFixture) -> None:
    clock = Clock()
    handler = AcceptErrors(clock=clock)
    context = {"message": AcceptErrors.MESSAGE, "exception": OSError(24, "Too many open files")}
    with caplog.at_level(logging.ERROR, logger="app.api.serving"):
        for i in range(2048 * 3):  # asyncio's retries: a backlog's worth a turn
            clock.now = i / 2048
            handler(None, context)  # type: ignore[arg-type]
    said = [r.getMessage() for r in caplog.records]
    assert len(said) == 3 and "Too many open files" in said[0], said
    assert "2048 times" in said[1]


def test_a_bad_setting_is_named(monkeypatch: pytest.MonkeyPatch) -> None:
    from app.main import Settings

    for bad in ("0", "-1", "soon", "inf"):
        monkeypatch.setenv("ALEX_HEADER_TIMEOUT", bad)
        with pytest.raises(SystemExit, match="ALEX_HEADER_TIMEOUT"):
            Settings()
    monkeypatch.setenv("ALEX_HEADER_TIMEOUT", "2.5")
    monkeypatch.setenv("ALEX_MAX_CONNECTIONS", "100")
    assert Settings().header_timeout == 2.5 and Settings().max_connections == 100
