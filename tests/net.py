"""Helpers for tests that run servers: a free loopback port, waiting for a condition, a live server."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import httpx

from devices.mosquitto import free_port


def wait_until(condition: Callable[[], bool], timeout: float = 5.0) -> bool:
    """Poll ``condition`` every 20 ms until it holds (True) or ``timeout`` seconds pass (False)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        # sleep: the one poll of the suite, for what another process or a library's thread does (a server
        # process, a broker, a browser), which no clock of ours can be advanced for.
        time.sleep(0.02)
    return False


def until(condition: Callable[[], bool], timeout: float = 10.0, what: str = "the condition") -> None:
    """:func:`wait_until`, failing the test with ``what`` if the condition never holds."""
    assert wait_until(condition, timeout), f"{what} did not happen within {timeout} s"


def healthy(base: str) -> bool:
    try:
        return httpx.get(f"{base}/api/health", timeout=0.5).status_code == 200
    except httpx.HTTPError:
        return False


@contextmanager
def running_server(db: str, *args: str, start_timeout: float = 15.0) -> Iterator[str]:
    """The real ``alex-server`` on a free loopback port (``args`` added), killed on exit; yields its URL."""
    port = free_port()
    proc = subprocess.Popen([sys.executable, "-m", "app.main", "--port", str(port), "--db", db, *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env={**os.environ, "ALEX_TOKEN": ""})
    base = f"http://127.0.0.1:{port}"
    try:
        if not wait_until(lambda: healthy(base), timeout=start_timeout):
            raise RuntimeError("the server did not start")
        yield base
    finally:
        proc.kill()
        proc.wait(timeout=10)
