"""Fixtures of the viewer's tests: a real headless Chromium (Debian's ``chromium``, driven by
Playwright; Playwright's own browser downloads are never used)."""

from __future__ import annotations

import os
import shutil

import pytest

CHROMIUM = os.environ.get("FGS_CHROMIUM") or shutil.which("chromium") or shutil.which("chromium-browser")


@pytest.fixture(scope="module")
def browser():
    """A launched headless Chromium; skips the test without the binary or Playwright."""
    if not CHROMIUM:
        pytest.skip("no chromium binary (apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(
            executable_path=CHROMIUM,
            args=["--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--use-gl=swiftshader"],
        )
        yield b
        b.close()


@pytest.fixture
def free_port():
    """A function giving a TCP port of 127.0.0.1 that is free now."""

    def pick() -> int:
        import socket

        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            return s.getsockname()[1]

    return pick
