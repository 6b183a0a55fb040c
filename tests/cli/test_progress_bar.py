"""Long runs show a rich progress bar on a terminal, and nothing but results when piped."""

from __future__ import annotations

import os
import select
import subprocess
import sys
from pathlib import Path

import pytest
from processes import reap


@pytest.mark.pty
def test_sweep_draws_a_progress_bar_on_a_terminal(tmp_path: Path) -> None:
    master, slave = os.openpty()
    argv = ["sweep", "--port", "fapemu://?baud=0", "--servo", "1", "--step", "4", "--no-record"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "fap_console.cli", *argv],
        stdin=slave,
        stdout=slave,
        stderr=slave,
        env={**os.environ, "TERM": "xterm", "XDG_STATE_HOME": str(tmp_path)},
    )
    os.close(slave)
    seen = b""
    try:
        while True:
            ready, _, _ = select.select([master], [], [], 10)
            if not ready:
                break
            try:
                chunk = os.read(master, 65536)
            except OSError:  # EIO: the command exited and closed the terminal
                break
            if not chunk:
                break
            seen += chunk
        assert proc.wait(30) == 0
    finally:
        reap(proc)
        os.close(master)
    assert b"/193" in seen  # the bar's "done/total" column
    assert "━".encode() in seen
    assert b"verified 193/193 frames" in seen


def test_no_progress_bar_when_stdout_is_not_a_terminal() -> None:
    argv = ["sweep", "--port", "fapemu://?baud=0", "--servo", "1", "--step", "4", "--no-record"]
    proc = subprocess.run(
        [sys.executable, "-m", "fap_console.cli", *argv],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0
    assert "\x1b" not in proc.stdout and "━" not in proc.stdout
    assert proc.stdout.splitlines()[1].startswith("verified 193/193 frames")
