"""`fap-console` alone starts the TUI on the chosen port; a bad config stops it first."""

from __future__ import annotations

import fcntl
import os
import select
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

import pytest
from processes import reap


def _read_until(fd: int, needle: bytes, proc: subprocess.Popen[bytes], timeout: float) -> bytes:
    seen = b""
    deadline = time.monotonic() + timeout
    while needle not in seen and time.monotonic() < deadline and proc.poll() is None:
        ready, _, _ = select.select([fd], [], [], 0.2)
        if ready:
            try:
                seen += os.read(fd, 65536)
            except OSError:  # EIO: the console closed its end
                break
    return seen


@pytest.mark.pty
def test_the_console_starts_on_the_given_port_and_quits_on_q(tmp_path: Path) -> None:
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))
    env = {**os.environ, "TERM": "xterm-256color", "XDG_STATE_HOME": str(tmp_path)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "fap_console.cli", "--port", "fapemu://?baud=0", "--no-record"],
        stdin=slave,
        stdout=slave,
        stderr=slave,
        env=env,
        start_new_session=True,
    )
    os.close(slave)
    try:
        screen = _read_until(master, b"DISARMED", proc, timeout=30)
        assert b"DISARMED" in screen, screen[-500:]
        os.write(master, b"q")
        _read_until(master, b"\0never", proc, timeout=15)
        assert proc.wait(15) == 0
    finally:
        reap(proc)
        os.close(master)


def test_a_bad_config_stops_the_console_before_it_starts(cli, tmp_path: Path) -> None:
    config = tmp_path / "bad.toml"
    config.write_text("[servo.1]\nname = 'rudder'\nlow = 10\nhigh = 10\n")
    run = cli("--config", str(config))
    assert run.code == 1
    assert run.out == ""  # no screen was drawn
    assert run.error_line() == (
        f"fap-console: bad config {config}, line 4, key servo.1.high: "
        "permitted angle needs two different ends, got low = high = 10"
    )
