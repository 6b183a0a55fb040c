"""Without a terminal the console refuses at once: exit 2, one line, no port opened, no capture.

`ssh host fap-console` without -t, a cron job or `fap-console < file` would give a
console whose STOP key waits for Enter (a line-buffered pipe) or whose screen
nobody sees. Each case gets the others right (a terminal everywhere else), so
each check is what refuses. The port is a listening TCP socket: opening it
would connect.
"""

from __future__ import annotations

import os
import select
import socket
import subprocess
import sys
from pathlib import Path

import pytest

NO_TERMINAL = (
    "fap-console needs a terminal; over SSH use ssh -t; headless commands: fap-console --help"
)


def _refused(tmp_path: Path, case: str) -> tuple[int, str, bool]:
    """Run the console in `case`; its exit code, its stderr, whether it opened the port."""
    listener = socket.create_server(("127.0.0.1", 0))
    port = f"socket://127.0.0.1:{listener.getsockname()[1]}"
    master, slave = os.openpty()
    stdin: int = slave
    stdout: int = slave
    env = {**os.environ, "TERM": "xterm-256color", "XDG_STATE_HOME": str(tmp_path / "state")}
    if case == "stdin-devnull":
        stdin = os.open(os.devnull, os.O_RDONLY)
    elif case == "stdin-pipe":
        stdin, feeder = os.pipe()
        os.write(feeder, b" q\n")  # even a STOP and a quit typed ahead are not taken
        os.close(feeder)
    elif case == "stdout-file":
        stdout = os.open(tmp_path / "out.txt", os.O_WRONLY | os.O_CREAT, 0o600)
    elif case == "term-dumb":
        env["TERM"] = "dumb"
    proc = subprocess.Popen(
        [sys.executable, "-m", "fap_console.cli", "--port", port],
        stdin=stdin,
        stdout=stdout,
        stderr=slave,
        env=env,
        start_new_session=True,
    )
    for fd in {stdin, stdout, slave}:
        os.close(fd)
    try:
        code = proc.wait(20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    err = b""
    while select.select([master], [], [], 0)[0]:
        try:
            chunk = os.read(master, 4096)
        except OSError:
            break
        if not chunk:
            break
        err += chunk
    os.close(master)
    opened = bool(select.select([listener], [], [], 0)[0])
    listener.close()
    return code, err.decode().replace("\r\n", "\n"), opened


@pytest.mark.pty
@pytest.mark.parametrize("case", ["stdin-devnull", "stdin-pipe", "stdout-file", "term-dumb"])
def test_the_console_refuses_to_start_without_a_terminal(tmp_path: Path, case: str) -> None:
    code, err, opened = _refused(tmp_path, case)
    assert code == 2
    lines = err.splitlines()
    assert len(lines) == 1, err
    if case == "term-dumb":
        assert "TERM=dumb is not supported" in lines[0]
    else:
        assert lines[0] == NO_TERMINAL
    assert not opened, "the console opened its port"
    assert not (tmp_path / "state").exists(), "a capture file (or its folder) was made"
    assert not (tmp_path / "out.txt").exists() or (tmp_path / "out.txt").read_bytes() == b""


def test_a_pipe_for_stderr_is_no_terminal_either(tmp_path: Path) -> None:
    """textual draws on stderr: with it in a file the screen would be there, unseen."""
    master, slave = os.openpty()
    env = {**os.environ, "TERM": "xterm-256color", "XDG_STATE_HOME": str(tmp_path)}
    run = subprocess.run(
        [sys.executable, "-m", "fap_console.cli", "--port", "fapemu://"],
        stdin=slave,
        stdout=slave,
        stderr=subprocess.PIPE,
        env=env,
        timeout=20,
        start_new_session=True,
    )
    os.close(slave)
    os.close(master)
    assert run.returncode == 2
    assert run.stderr.decode() == NO_TERMINAL + "\n"
