"""The browser tests drive Debian's chromium with playwright (``.ci/run`` installs chromium)."""

from __future__ import annotations

import os
import shutil

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


ARGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking"]


@pytest.fixture(scope="module")
def playwright():
    playwright_api = pytest.importorskip("playwright.sync_api")
    if CHROMIUM is None:
        if os.environ.get("ALEX_CI"):
            pytest.fail("Debian's chromium is not installed, and CI needs it (apt-get install chromium)")
        pytest.skip("Debian's chromium is not installed (.ci/run installs it)")
    with playwright_api.sync_playwright() as p:
        yield p


@pytest.fixture(scope="module")
def browser(playwright):
    b = playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)
    yield b
    b.close()


@pytest.fixture
def another_browser(playwright):
    """A second Chromium, for a second viser tab: without a GPU, two viser pages of one browser share its
    renderer process, whose software WebGL then starves the second page (it never gets its panel)."""
    b = playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)
    yield b
    b.close()
