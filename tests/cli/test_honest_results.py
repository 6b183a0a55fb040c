"""Results that do not lie: a loopback is not a board, and no board is faster than its wire."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from fap_console.capture import read_capture
from fap_console.commands import sweep as sweep_command
from fap_console.commands.honesty import wire_baud, wire_limit
from fap_console.config import ConsoleConfig

LOOPBACK = "loop:// sends back exactly what it is sent: is this a loopback"

COMMANDS = [
    ["send", "1", "2"],
    ["fast-write", "--yes", "1", "2", "3"],
    ["read"],
    ["read", "--fast"],
    ["sweep", "--servo", "1", "--step", "64"],
    ["check"],
]


@pytest.mark.parametrize("command", COMMANDS, ids=[" ".join(c) for c in COMMANDS])
def test_nothing_verifies_on_a_loopback(cli, command: list[str]) -> None:
    run = cli(command[0], "--port", "loop://", "--no-record", *command[1:])
    assert run.code == 1
    assert LOOPBACK in run.error_line()


def test_check_shows_which_reads_came_back_as_sent(cli) -> None:
    run = cli("check", "--port", "loop://", "--no-record", "--json")
    rows = {r["check"]: r for r in map(json.loads, run.out.splitlines()[:-1])}
    assert rows["read servo 2 (elevator)"]["got"] == (
        "read reply 1 (04 01 AA): the request itself came back"
    )
    assert rows["read servo 2 (elevator)"]["pass"] is False


def test_a_sweep_on_a_loopback_sends_no_sweep_frames(cli, tmp_path: Path) -> None:
    capture = tmp_path / "c.jsonl"
    run = cli("sweep", "--port", "loop://", "--record", str(capture), "--servo", "2")
    assert run.code == 1
    sent = [r.data.hex() for r in read_capture(capture) if r.dir == "tx"]
    # The two probes, then only the failsafe value (harmless, and what every exit sends).
    # The boot wait's read (a loopback "answers" it), then the check that unmasks it.
    assert sent == ["06000000aa", "065aa53caa", "06a55ac3aa", "0180aa"]
    assert "failsafe: servo 2 (elevator) to 128 (50.1°) sent, but no board is there" in run.out


def test_a_fresh_board_reading_zeros_is_not_taken_for_a_loopback(cli) -> None:
    # 06 00 00 00 AA comes back from a board whose servos read 0: the probe settles it.
    run = cli("read", "--port", "fapemu://?baud=0", "--no-record", "--fast", "--json")
    assert run.code == 0, run.err
    assert json.loads(run.out)["values"] == [0, 0, 0]


def test_an_unpaced_emulator_has_no_wire_limit_to_compare(cli) -> None:
    run = cli("sweep", "--port", "fapemu://?baud=0", "--no-record", "--servo", "1",
              "--step", "64")  # fmt: skip
    assert run.code == 0
    assert "(no wire limit to compare with: the emulator at baud=0 is unpaced)" in run.out


def test_a_paced_board_is_measured_against_its_own_wire(cli) -> None:
    run = cli("sweep", "--port", "fapemu://?baud=19200", "--no-record", "--json",
              "--servo", "1", "--step", "64")  # fmt: skip
    record = json.loads(run.out)
    assert run.code == 0, run.err
    # The auto window grew past 1: the sending wire at 19200 baud, 3-byte frames.
    assert record["window_max"] > 1
    assert (record["wire_baud"], record["theoretical_per_s"]) == (19200, 640.0)
    assert 0 < record["ratio"] <= 1.05 and record["faster_than_wire"] is False


@pytest.mark.pty
def test_a_rate_faster_than_the_wire_fails_the_sweep(cli, pty_board_with, monkeypatch) -> None:
    # An unpaced board behind a real serial device, the console told 9600 baud:
    # the echoes are right, but no board on a 9600-baud wire answers this fast. The
    # sweep's stopwatch reads 10 ms for the run: on a loaded machine the loopback itself
    # fell under 160/s, and what is tested is the verdict on a rate no wire gives.
    readings = iter([0.0, 0.01])
    monkeypatch.setattr(sweep_command, "time", SimpleNamespace(perf_counter=lambda: next(readings)))
    port = pty_board_with("--baud", "0")
    run = cli(
        "sweep", "--port", port, "--no-record", "--servo", "1", "--step", "8", "--window", "1"
    )  # fmt: skip
    assert run.code == 1
    line = run.error_line()
    assert "frames/s is faster than the wire at 9600 baud allows (160/s)" in line
    assert "is this a loopback, not a board?" in line
    assert "FASTER than the 160.0/s stop-and-wait limit at 9600 baud" in run.out


@pytest.mark.parametrize(
    ("port", "baud", "expected"),
    [
        ("fapemu://", 115200, 9600),
        ("fapemu://bench?baud=19200&drop=3", 9600, 19200),
        ("fapemu://?baud=0", 9600, None),
        ("/dev/ttyUSB0", 57600, 57600),
        ("socket://localhost:7000", 9600, 9600),
    ],
)
def test_the_wire_baud_is_the_emulators_own_or_the_configured_one(
    port: str, baud: int, expected: int | None
) -> None:
    assert wire_baud(port, ConsoleConfig(baud=baud))[0] == expected


def test_the_wire_limit_is_stop_and_wait_or_the_sending_wire() -> None:
    assert wire_limit(9600, 1) == 160.0
    assert wire_limit(9600, 2) == wire_limit(9600, 8) == 320.0
    assert wire_limit(None, 1) is None
