"""A noisy line and a pulled cable, as the failsafe tests need them (issue 15).

`fault noise N`: the next N servo commands reach the board damaged (answered
0xFD, nothing applied). `unplug TIME` (3s) on `fap-emulator --pty`: the console's
open port fails as a pulled USB adapter's does, the path is gone for that long,
then a new pseudo-terminal is there at the same path, the board behind it with
the state it kept (it has its own power).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import serial
from board_answers import FD, exchange
from emulator_procs import EmulatorProcess
from hypothesis import given, settings
from hypothesis import strategies as st

from emulator import BoardConfig, BoardModel
from emulator.options import OptionError, parse_query
from fap_console.protocol import ReadIn, SetServo

Start = Callable[..., EmulatorProcess]


def answer(model: BoardModel, data: bytes, t: float) -> bytes:
    model.write(data, t)
    return model.read(t + 1.0)


def test_noise_damages_the_next_servo_commands_only_and_counts_down() -> None:
    model = BoardModel(BoardConfig(baud=0))
    model.injector.set("noise", 2)
    t = 0.0
    assert answer(model, ReadIn(0).encode(), t) == b"\x04\x00\xaa"  # reads pass untouched
    assert answer(model, SetServo(3, 192).encode(), t := t + 2) == FD
    assert answer(model, SetServo(1, 50).encode(), t := t + 2) == FD
    assert model.firmware.commanded == (0, 0, 0, 0)  # nothing applied
    assert model.injector.faults.noise == 0
    assert answer(model, SetServo(3, 192).encode(), t := t + 2) == SetServo(3, 192).encode()
    assert model.firmware.commanded == (0, 0, 192, 0)
    assert model.injector.counters["damaged"] == 2
    assert model.firmware.counters["checksum_errors"] == 2


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 6), st.lists(st.integers(0, 255), min_size=1, max_size=10))
def test_exactly_n_servo_commands_are_damaged(n: int, values: list[int]) -> None:
    model = BoardModel(BoardConfig(baud=0))
    model.injector.set("noise", n)
    answers = [answer(model, SetServo(1, v).encode(), 2.0 * k) for k, v in enumerate(values)]
    damaged = min(n, len(values))
    assert answers[:damaged] == [FD] * damaged
    assert answers[damaged:] == [SetServo(1, v).encode() for v in values[damaged:]]
    assert model.firmware.commanded[0] == (values[-1] if len(values) > n else 0)


def test_noise_is_an_option_everywhere_faults_are() -> None:
    assert parse_query("noise=3").faults == {"noise": 3}
    with pytest.raises(OptionError, match="noise"):
        parse_query("noise=-1")


@pytest.mark.pty
def test_unplug_on_a_pty_fails_the_open_port_and_keeps_the_board_s_state(
    start_emulator: Start, tmp_path: Path
) -> None:
    link = tmp_path / "board"
    emu = start_emulator("--pty", str(link), "--baud", "0")
    assert emu.line().startswith("/dev/")
    assert "connect with: fap-console --port" in emu.err_line()  # the greeting, then replies
    port = serial.Serial(str(link), 9600, timeout=2)
    assert exchange(port, SetServo(3, 192).encode(), 3) == SetServo(3, 192).encode()
    pulled = time.monotonic()  # before asking: the board unplugs before it answers
    assert emu.control("unplug 1.5s") == "unplugged for 1.5 s"
    with pytest.raises((serial.SerialException, OSError)):
        # The console's side: the device reports readiness to read but returns no
        # data (or EIO), as when a USB adapter is pulled.
        port.write(ReadIn(2).encode())
        port.read(3)
    port.close()
    assert not os.path.lexists(link)
    assert emu.control("mode manual") == "mode manual"  # the switch still works
    status = emu.control("status")
    assert "commanded=0,0,192,0" in status and "mode=manual" in status
    assert emu.err_line(5) == "replugged"
    assert time.monotonic() - pulled >= 1.5
    port = serial.Serial(str(link), 9600, timeout=2)  # the same path, a new pty
    assert exchange(port, ReadIn(2).encode(), 3) != b""
    assert exchange(port, SetServo(3, 0).encode(), 3) == b"\xff\xfe\xaa"  # still MANUAL
    port.close()


@pytest.mark.pty
def test_bad_unplug_lines_are_one_line_errors(start_emulator: Start, tmp_path: Path) -> None:
    emu = start_emulator("--pty", str(tmp_path / "board"), "--baud", "0")
    assert emu.line().startswith("/dev/")
    assert "connect with: fap-console --port" in emu.err_line()  # the greeting, then replies
    for line in (
        "unplug",
        "unplug soon",
        "unplug 3",
        "unplug 0",
        "unplug -2",
        "unplug 9999",
        "replug now",
    ):
        emu.send(line)
        said = emu.err_line()
        assert said.startswith("error: ") and "\n" not in said, line
    assert emu.control("replug") == "replugged"  # plugged in already: nothing to do


@pytest.mark.pty
def test_a_tcp_board_has_no_cable_to_pull(start_emulator: Start) -> None:
    emu = start_emulator("--tcp", "127.0.0.1:0")
    assert emu.line().startswith("socket://")
    emu.send("unplug 1s")
    assert emu.err_line() == "error: unplug: only a --pty board can be unplugged"
