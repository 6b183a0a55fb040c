"""`send` and `fast-write`: a servo whose failsafe is 0 goes above it only with --yes."""

from __future__ import annotations

from pathlib import Path

import pytest
from processes import answer_on_a_terminal

from emulator import get_board

GATED = [
    (
        ["send", "3", "255"],
        "fap-console: send sets servo 3 (throttle) to 255 and its failsafe is 0 "
        "(a motor or a release?): add --yes to confirm",
    ),
    (
        ["fast-write", "128", "128", "255"],
        "fap-console: fast-write sets servo 3 (throttle) to 255 and its failsafe is 0 "
        "(a motor or a release?): add --yes to confirm",
    ),
]


@pytest.mark.parametrize(("command", "line"), GATED, ids=["send", "fast-write"])
def test_the_throttle_above_its_failsafe_needs_yes_and_nothing_is_sent_without_it(
    cli, board_name: str, command: list[str], line: str
) -> None:
    board = get_board(board_name)
    port = f"fapemu://{board_name}?baud=0"
    run = cli(command[0], "--port", port, "--no-record", *command[1:])
    assert run.code == 2
    assert run.error_line() == line
    assert board.requests() == [] and board.commanded == (0, 0, 0, 0)
    yes = cli(command[0], "--port", port, "--no-record", "--yes", *command[1:])
    assert yes.code == 0, yes.err
    assert board.commanded[2] == 255


def test_the_gate_comes_before_the_port_is_opened(cli) -> None:
    # A port that does not exist is never tried: the refusal is the only line.
    run = cli("send", "--port", "/dev/fap-no-such-port", "--no-record", "3", "1")
    assert run.code == 2
    assert "add --yes to confirm" in run.error_line()


def test_the_gate_follows_the_config_failsafes(cli, tmp_path: Path, board_name: str) -> None:
    # Only a servo whose failsafe is 0, only above it.
    board = get_board(board_name)
    port = f"fapemu://{board_name}?baud=0"
    assert cli("send", "--port", port, "--no-record", "3", "0").code == 0
    assert cli("send", "--port", port, "--no-record", "1", "255").code == 0
    assert cli("fast-write", "--port", port, "--no-record", "255", "255", "0").code == 0
    assert board.commanded[:3] == (255, 255, 0)
    config = tmp_path / "c.toml"
    config.write_text("[servo.3]\nfailsafe = 40\n[servo.1]\nfailsafe = 0\n")
    throttle = cli("send", "--port", "fapemu://?baud=0", "--config", str(config),
                   "--no-record", "3", "255")  # fmt: skip
    assert throttle.code == 0, throttle.err
    rudder = cli("fast-write", "--port", "fapemu://?baud=0", "--config", str(config),
                 "--no-record", "5", "128", "128")  # fmt: skip
    assert rudder.code == 2 and "servo 1 (rudder) to 5" in rudder.error_line()


@pytest.mark.pty
def test_on_a_terminal_send_asks_and_a_no_sends_nothing() -> None:
    argv = ["send", "--port", "fapemu://?baud=0", "--no-record", "3", "200"]
    returncode, out, err = answer_on_a_terminal(argv, b"n\n")
    assert returncode == 1, err
    assert b"Send it? [y/N]" in err and out == b""
    assert err.endswith(
        b"fap-console: send of servo 3 (throttle) to 200 not confirmed: nothing was sent\n"
    )
