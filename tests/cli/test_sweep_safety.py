"""`sweep` and the aircraft: the swept servo goes back to its failsafe value on every exit."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from emulator import forget_board, get_board
from fap_console.capture import read_capture

ELEVATOR_FAILSAFE = 77
CONFIG = f"[servo.2]\nfailsafe = {ELEVATOR_FAILSAFE}\n"


@pytest.fixture
def board_name(request: pytest.FixtureRequest) -> Iterator[str]:
    name = f"cli-safety-{os.getpid()}-{request.node.name}".replace("[", "-").replace("]", "")
    name = "".join(c if c.isalnum() or c in "._-" else "-" for c in name)
    yield name
    forget_board(name)


def _config(tmp_path: Path) -> Path:
    path = tmp_path / "console.toml"
    path.write_text(CONFIG)
    return path


def _frames(capture: Path, direction: str) -> list[bytes]:
    return [r.data for r in read_capture(capture) if r.dir == direction]


def _wait_for_lines(path: Path, count: int, proc: subprocess.Popen[str], timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            pytest.fail(f"console exited early: {proc.communicate()}")
        if path.exists() and path.read_text().count("\n") >= count:
            return
        time.sleep(0.02)  # polling a file another process writes: there is no event to wait on
    proc.kill()
    pytest.fail(f"{path} never had {count} lines")


@pytest.mark.parametrize(
    ("sig", "code"),
    [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGHUP, 129)],
    ids=["SIGINT", "SIGTERM", "SIGHUP"],
)
def test_a_sweep_stopped_by_a_signal_sends_the_failsafe_value_last(
    tmp_path: Path, sig: signal.Signals, code: int
) -> None:
    capture = tmp_path / "c.jsonl"
    argv = ["sweep", "--port", "fapemu://", "--config", str(_config(tmp_path))]
    argv += ["--record", str(capture), "--servo", "2", "--repeat", "50"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "fap_console.cli", *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        _wait_for_lines(capture, 20, proc, timeout=20)
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == code, err
    assert "Traceback" not in err
    failsafe = bytes([0x01, ELEVATOR_FAILSAFE, 0xAA])
    sent = _frames(capture, "tx")
    assert sent[-1] == failsafe  # the last thing the elevator was told
    assert b"".join(_frames(capture, "rx")).endswith(failsafe)  # and the board echoed it
    lines = [line for line in out.splitlines() if "failsafe" in line]
    assert lines == [f"failsafe: servo 2 (elevator) to {ELEVATOR_FAILSAFE} (38.1°) sent and echoed"]


def test_a_sweep_that_fails_still_returns_the_servo_to_failsafe(
    cli, tmp_path: Path, board_name: str
) -> None:
    board = get_board(board_name)
    url = f"fapemu://{board_name}?baud=0&corrupt=7"
    run = cli(
        "sweep", "--port", url, "--config", str(_config(tmp_path)), "--no-record",
        "--servo", "2", "--step", "32",
    )  # fmt: skip
    assert run.code == 1
    assert "sweep failed" in run.error_line()
    assert board.commanded[1] == ELEVATOR_FAILSAFE
    assert "failsafe: servo 2 (elevator) to 77 (38.1°) sent and echoed" in run.out


def test_a_sweep_that_completes_ends_at_failsafe(cli, tmp_path: Path, board_name: str) -> None:
    board = get_board(board_name)
    run = cli(
        "sweep", "--port", f"fapemu://{board_name}?baud=0", "--config", str(_config(tmp_path)),
        "--no-record", "--servo", "2", "--step", "64",
    )  # fmt: skip
    assert run.code == 0, run.err
    assert board.commanded[1] == ELEVATOR_FAILSAFE
    assert run.out.splitlines()[-1] == (
        "failsafe: servo 2 (elevator) to 77 (38.1°) sent and echoed"
    )


def test_a_failsafe_that_gets_no_answer_fails_the_run_and_says_so(cli) -> None:
    run = cli("sweep", "--port", "fapemu://?drop=all", "--no-record", "--servo", "1")
    assert run.code == 1
    (line,) = [x for x in run.out.splitlines() if "failsafe" in x]
    assert line.startswith("failsafe NOT confirmed: servo 1 (rudder) to 128")
