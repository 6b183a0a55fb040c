"""Boards that reset when the port opens: the boot wait makes read, send and check work."""

from __future__ import annotations

import re
import time
from collections.abc import Callable

import pytest

from fap_console.bootwait import WAITING

BOOTING = "fapemu://?baud=0&boot=1500"
"""A board deaf for 1.5 s after every open (an Arduino resetting on DTR)."""


@pytest.mark.parametrize(
    "argv",
    [
        ["read"],
        ["send", "1", "200"],
        ["check"],
    ],
    ids=["read", "send", "check"],
)
def test_commands_wait_for_a_board_that_resets_on_open(cli, argv: list[str]) -> None:
    started = time.monotonic()
    run = cli(argv[0], "--port", BOOTING, "--no-record", *argv[1:])
    assert run.code == 0, run.err
    assert WAITING in run.err  # said once, while waiting
    assert run.err.count(WAITING) == 1
    assert time.monotonic() - started >= 1.4  # it really waited for the board


@pytest.mark.parametrize("argv", [["read"], ["send", "1", "200"], ["check"]])
def test_without_the_boot_wait_they_fail_as_before(cli, argv: list[str]) -> None:
    run = cli(argv[0], "--port", BOOTING, "--no-record", "--boot-wait", "0", *argv[1:])
    assert run.code == 1
    assert WAITING not in run.err


@pytest.mark.pty
@pytest.mark.parametrize("argv", [["read"], ["send", "1", "200"], ["check"]])
def test_a_pty_board_that_resets_on_open(cli, pty_board_with: Callable[..., str], argv) -> None:
    port = pty_board_with("--boot-ms", "1500")
    run = cli(argv[0], "--port", port, "--no-record", *argv[1:])
    assert run.code == 0, run.err
    assert WAITING in run.err
    failed = cli(argv[0], "--port", port, "--no-record", "--boot-wait", "0", *argv[1:])
    assert failed.code == 1


def test_a_board_that_never_answers_gets_the_timeout_with_a_hint(cli) -> None:
    run = cli("read", "--port", "fapemu://?baud=0&drop=all", "--no-record", "--boot-wait", "0.5")
    assert run.code == 1
    assert WAITING in run.err  # first the wait, then the one error line
    line = run.err.splitlines()[-1]
    assert "no answer to read servo 1" in line
    assert "did not answer within 0.5 s of opening the port" in line
    assert "rebooting, or it is not this board" in line


def test_a_healthy_board_says_nothing_about_waiting(cli) -> None:
    run = cli("read", "--port", "fapemu://?baud=0", "--no-record")
    assert run.code == 0
    assert WAITING not in run.err


def test_boot_wait_on_the_command_line_and_in_the_config(cli, tmp_path) -> None:
    bad = cli("read", "--port", "fapemu://", "--boot-wait", "-1")
    assert bad.code == 2 and "--boot-wait" in bad.err
    config = tmp_path / "c.toml"
    config.write_text("boot_wait = 0\n")
    run = cli("read", "--config", str(config), "--port", BOOTING, "--no-record")
    assert run.code == 1  # boot_wait = 0 in the file: no wait
    config.write_text('boot_wait = "soon"\n')
    run = cli("read", "--config", str(config), "--port", BOOTING, "--no-record")
    assert run.code == 1 and "line 1, key boot_wait" in run.err


def test_check_explains_a_usb_latency_timer_once(cli) -> None:
    run = cli("check", "--port", "fapemu://?latency=16ms", "--no-record")
    assert run.code == 0
    text = " ".join(run.out.split())
    # The emulator is no USB serial device: no latency timer file is named for it.
    assert text.count("ms over the wire; the port is no USB serial device") == 1
    assert "latency_timer" not in text
    # ~23 ms where the wire needs 6.6 (more on a loaded machine, never less than 16)
    found = re.search(r"round trips (\d+)", text)
    assert found and int(found[1]) >= 16, text


def test_check_on_a_healthy_board_says_nothing_about_latency(cli) -> None:
    run = cli("check", "--port", "fapemu://", "--no-record")
    assert run.code == 0
    assert "latency" not in run.out


def test_sweep_explains_a_usb_latency_timer_once(cli) -> None:
    run = cli("sweep", "--port", "fapemu://?latency=16ms", "--no-record", "--servo", "1",
              "--step", "16")  # fmt: skip
    assert run.code == 0
    assert run.out.count("ms over the wire; the port is no USB serial device") == 1
