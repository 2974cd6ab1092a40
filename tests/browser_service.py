"""Headless Chromium for the browser tests: Debian's ``chromium`` package driven by Playwright.

Playwright's own browser download cannot work here, so the Debian executable found on PATH is
passed to Playwright. When it is missing and we run as root, it is installed with
``apt-get update && apt-get install -y chromium``; otherwise the test is skipped with the reason
(tests/conftest.py turns that skip into a failure under CI=true).
"""

from __future__ import annotations

import os
import shutil
import subprocess

import pytest

CHROMIUM_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run",
)
_NAMES = ("chromium", "chromium-browser")


def find_chromium() -> str | None:
    for name in _NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def chromium_executable() -> str:
    """The chromium executable (installing it as root when missing), or pytest.skip."""
    path = find_chromium()
    if path:
        return path
    if hasattr(os, "geteuid") and os.geteuid() == 0 and shutil.which("apt-get"):
        env = {**os.environ, "DEBIAN_FRONTEND": "noninteractive"}
        for cmd in (["apt-get", "update"], ["apt-get", "install", "-y", "chromium"]):
            done = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
            if done.returncode != 0:
                pytest.skip(f"could not install Debian's chromium ({' '.join(cmd)} failed: "
                            f"{done.stderr.strip()[-300:]})")
        path = find_chromium()
        if path:
            return path
        pytest.skip("apt-get installed chromium but no chromium executable is on PATH")
    pytest.skip("Debian's chromium is not on PATH and we are not root to apt-get install it "
                "(run: sudo apt-get install -y chromium)")


def launch_browser(playwright):
    """A headless Chromium browser (software WebGL via SwiftShader)."""
    return playwright.chromium.launch(executable_path=chromium_executable(),
                                      headless=True, args=list(CHROMIUM_FLAGS))
