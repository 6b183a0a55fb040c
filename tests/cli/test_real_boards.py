"""Setups the emulator alone does not make: ser2net's RFC 2217, a port another program holds."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from processes import stop_all
from waiting import wait_for

pytestmark = [
    pytest.mark.pty,
    pytest.mark.skipif(sys.platform == "win32", reason="pseudo-terminals and ser2net are POSIX"),
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _listening(port: int, proc: subprocess.Popen[bytes], timeout: float = 10) -> None:
    def accepts() -> bool:
        if proc.poll() is not None:
            pytest.fail(f"ser2net exited {proc.returncode}: {proc.stderr.read().decode()}")  # type: ignore[union-attr]
        try:
            with socket.create_connection(("127.0.0.1", port), timeout=1):
                return True
        except OSError:
            return False

    wait_for(accepts, f"ser2net listening on 127.0.0.1:{port}", timeout)


@pytest.fixture
def ser2net(tmp_path: Path) -> Iterator[Callable[[str], str]]:
    """`ser2net(device)`: a real ser2net serving `device` as RFC 2217; its plain URL."""
    binary = shutil.which("ser2net")
    if binary is None:
        if os.environ.get("CI", "").lower() == "true":
            pytest.fail("ser2net is not installed (.ci/run installs it: apt-get install ser2net)")
        pytest.skip("ser2net is not installed (apt-get install ser2net)")
    procs: list[subprocess.Popen[bytes]] = []

    def start(device: str) -> str:
        port = _free_port()
        config = tmp_path / f"ser2net{len(procs)}.yaml"
        config.write_text(
            "connection: &board\n"
            f"  accepter: telnet(rfc2217),tcp,127.0.0.1,{port}\n"
            f"  connector: serialdev,{device},9600n81,local\n"
            "  options:\n"
            "    kickolduser: true\n"
        )
        # -n: stay in the foreground (ours to stop); -u: no UUCP lock files in /var/lock.
        proc = subprocess.Popen(
            [binary, "-n", "-u", "-c", str(config), "-P", str(tmp_path / "ser2net.pid")],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        procs.append(proc)
        _listening(port, proc)
        return f"rfc2217://127.0.0.1:{port}"

    try:
        yield start
    finally:
        stop_all(procs)


def test_ser2net_rfc2217_works_by_its_plain_url(cli, pty_board, ser2net) -> None:
    url = ser2net(pty_board)
    run = cli("send", "--port", url, "--no-record", "1", "77")
    assert run.code == 0, run.err
    # A second connection (ser2net reopens the device): the board kept the value.
    run = cli("read", "--port", url, "--no-record", "--json")
    assert run.code == 0, run.err
    assert '"values": [77, 0, 0, 0]' in run.out


@pytest.fixture
def holder() -> Iterator[Callable[[str], subprocess.Popen[bytes]]]:
    """`holder(path)`: another program (sleep) with the device open, as `screen` would."""
    procs: list[subprocess.Popen[bytes]] = []

    def start(path: str) -> subprocess.Popen[bytes]:
        with open(path, "rb", buffering=0) as f:
            procs.append(subprocess.Popen(["sleep", "60"], stdin=f))
        return procs[-1]

    try:
        yield start
    finally:
        for proc in procs:
            proc.kill()
            proc.wait()


def test_a_board_another_program_holds_is_refused_and_share_opens_it(
    cli, pty_board, holder
) -> None:
    other = holder(pty_board)
    real = os.path.realpath(pty_board)
    run = cli("read", "--port", pty_board, "--no-record")
    assert run.code == 1
    line = run.error_line()
    assert line.startswith(f"fap-console: port {pty_board} ({real}) is busy: already open in ")
    # The holder is named; a parallel test's process may be named beside it (seen once in a
    # loaded CI run: a python that had the pty open for a moment).
    assert f"sleep (PID {other.pid})" in line
    assert line.endswith("; close it, or use --share")
    run = cli("read", "--port", pty_board, "--no-record", "--share", "--json")
    assert run.code == 0, run.err
    assert '"values": [0, 0, 0, 0]' in run.out
