"""Debian's Mosquitto broker on a loopback port, in a folder of its own: for tests, benches and trials.

A real deployment runs its broker as a service; this starts one as a child process with a generated
configuration: anonymous, or with a password file (``mosquitto_passwd``) and an ACL that gives each
user the topics of its own worlds only::

    user rover-a
    topic readwrite alex/rover-a/#

>>> Mosquitto.acl_text({"rover-a": ["rover-a"]})
'user rover-a\\ntopic readwrite alex/rover-a/#\\n'
"""

from __future__ import annotations

import os
import pwd
import shutil
import socket
import subprocess
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

from .topics import PREFIX, Broker

BINARY = "mosquitto"
PASSWD = "mosquitto_passwd"


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def available() -> bool:
    """Whether the broker and its password tool are installed (Debian: ``apt-get install mosquitto``)."""
    return bool(shutil.which(BINARY) or Path("/usr/sbin/mosquitto").exists()) and bool(shutil.which(PASSWD))


def _binary() -> str:
    return shutil.which(BINARY) or "/usr/sbin/mosquitto"


class Mosquitto:
    """One broker: ``start``, ``stop``, ``restart`` (same port, same users), ``kill``.

    ``users`` maps user names to passwords (none: anonymous access); ``worlds`` maps each user to the
    worlds whose topics it may read and write (a user not in it may use every world).
    """

    def __init__(self, folder: str | Path, port: int | None = None, users: Mapping[str, str] | None = None,
                 worlds: Mapping[str, Sequence[str]] | None = None, message_size_limit: int = 0) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.port = port or free_port()
        self.users = dict(users or {})
        self.worlds = {u: list(w) for u, w in (worlds or {}).items()}
        self.message_size_limit = message_size_limit
        self.process: subprocess.Popen | None = None
        self.config = self.folder / "mosquitto.conf"
        self.log = self.folder / "mosquitto.log"
        self._write_config()

    @staticmethod
    def acl_text(worlds: Mapping[str, Sequence[str]], everyone: Sequence[str] = ()) -> str:
        lines = []
        for user, names in worlds.items():
            lines.append(f"user {user}")
            lines += [f"topic readwrite {PREFIX}/{w}/#" for w in names]
        for user in everyone:
            lines += [f"user {user}", f"topic readwrite {PREFIX}/#"]
        return "\n".join(lines) + "\n"

    def _write_config(self) -> None:
        # Started as root, mosquitto drops to the user "mosquitto", who cannot read this folder: stay us.
        lines = [f"user {pwd.getpwuid(os.getuid()).pw_name}", f"listener {self.port} 127.0.0.1",
                 "set_tcp_nodelay true", "persistence false", f"log_dest file {self.log}",
                 "log_type error", "log_type warning", "log_type notice", "log_type information"]
        if self.message_size_limit:
            lines.append(f"message_size_limit {self.message_size_limit}")
        if self.users:
            passwd = self.folder / "passwd"
            passwd.unlink(missing_ok=True)
            passwd.touch(mode=0o600)
            for user, password in self.users.items():
                subprocess.run([PASSWD, "-b", str(passwd), user, password], check=True, capture_output=True)
            acl = self.folder / "acl"
            acl.write_text(self.acl_text(self.worlds, [u for u in self.users if u not in self.worlds]))
            lines += ["allow_anonymous false", f"password_file {passwd}", f"acl_file {acl}"]
        else:
            lines.append("allow_anonymous true")
        self.config.write_text("\n".join(lines) + "\n")

    def url(self, user: str | None = None) -> str:
        """``mqtt://[user:password@]127.0.0.1:port``."""
        who = f"{user}:{self.users[user]}@" if user else ""
        return f"mqtt://{who}127.0.0.1:{self.port}"

    def broker(self, user: str | None = None) -> Broker:
        return Broker.parse(self.url(user))

    def start(self, timeout: float = 10.0) -> Mosquitto:
        """Start the broker and wait until it takes connections; ``RuntimeError`` with its log if not."""
        self.process = subprocess.Popen([_binary(), "-c", str(self.config)], stdout=subprocess.DEVNULL,
                                        stderr=subprocess.PIPE)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(f"mosquitto exited ({self.process.returncode}): {self._tail()}")
            try:
                with socket.create_connection(("127.0.0.1", self.port), timeout=0.2):
                    return self
            except OSError:
                time.sleep(0.05)
        self.stop()
        raise RuntimeError(f"mosquitto did not listen on {self.port} within {timeout} s: {self._tail()}")

    def _tail(self) -> str:
        text = self.log.read_text() if self.log.exists() else ""
        if self.process and self.process.stderr and self.process.poll() is not None:
            text += self.process.stderr.read().decode(errors="replace")
        return text[-800:]

    def stop(self) -> None:
        if self.process and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.process = None

    def kill(self) -> None:
        """``kill -9``: the broker vanishes without a word to its clients."""
        if self.process and self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        self.process = None

    def restart(self, down_s: float = 0.0) -> None:
        self.stop()
        time.sleep(down_s)
        self.start()

    def __enter__(self) -> Mosquitto:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
