"""The README's commands run as written, in order, on a copy of the repository.

Every ``sh`` block of the README after its first (the two commands that set a machine up, ``make test``
and ``make run``, which is how this suite got here) is run in one shell, one after the other, in a copy
of the repository's files whose ``.venv`` is this one, with the server running there as ``make run``
starts it (on free ports: its address in the commands is the only thing changed). The blocks are the
README's own text: a command that stops working fails here.
"""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from tests.net import free_port, healthy, wait_until

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"^```sh\n(.*?)^```", re.S | re.M)


def readme_blocks() -> list[str]:
    return BLOCK.findall((ROOT / "README.md").read_text())


def test_the_readme_shows_the_two_commands_first() -> None:
    first = readme_blocks()[0]
    assert "make test" in first and "make run" in first


@pytest.mark.slow
def test_the_readmes_commands_run_as_written(tmp_path: Path) -> None:
    for tool in ("mosquitto", "git"):
        if shutil.which(tool) is None:
            if os.environ.get("ALEX_CI"):
                pytest.fail(f"the README's commands need {tool}")
            pytest.skip(f"the README's commands need {tool}")
    copy = tmp_path / "alex"
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    for name in files:
        if (ROOT / name).is_file():
            (copy / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / name, copy / name)
    (copy / ".venv").symlink_to(Path(sys.executable).resolve().parents[1] if not (ROOT / ".venv").exists()
                                else ROOT / ".venv")
    port, ui = free_port(), free_port()
    env = {**os.environ, "MINARI_DATASETS_PATH": str(tmp_path / "minari"), "HOME": str(tmp_path)}
    env.pop("ALEX_DB", None)
    server = subprocess.Popen([str(copy / ".venv/bin/alex-server"), "--port", str(port), "--viser-port", str(ui),
                               "--no-ui"], cwd=copy, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        assert wait_until(lambda: healthy(f"http://127.0.0.1:{port}"), timeout=30), "the server did not start"
        script = "set -euo pipefail\n" + "\n".join(readme_blocks()[1:]).replace("127.0.0.1:8000", f"127.0.0.1:{port}")
        # Into a file, not a pipe: what a block starts in the background (the broker) keeps its output
        # open after the script ends; the script's own end is what is waited for.
        with open(tmp_path / "out.txt", "w+") as log:
            run = subprocess.Popen(["bash", "-c", script], cwd=copy, env=env, stdout=log, stderr=subprocess.STDOUT,
                                   text=True, start_new_session=True)
            try:
                run.wait(timeout=600)
            finally:
                with contextlib.suppress(ProcessLookupError):  # what the blocks left running
                    os.killpg(run.pid, signal.SIGKILL)
            log.seek(0)
            out = log.read()
        assert run.returncode == 0, out[-4000:]
    finally:
        server.terminate()
        server.wait(timeout=20)
