"""Helpers for tests that run the console as a subprocess."""

from __future__ import annotations

import subprocess
import time
from pathlib import Path

import pytest


def wait_for_lines(path: Path, count: int, proc: subprocess.Popen[str], timeout: float) -> None:
    """Until `path` (written by `proc`) has `count` lines; fails if `proc` exits first."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"console exited early: {proc.communicate()}")
        if path.exists() and path.read_text().count("\n") >= count:
            return
        time.sleep(0.02)  # polling a file another process writes: there is no event to wait on
    proc.kill()
    pytest.fail(f"{path} never had {count} lines")
