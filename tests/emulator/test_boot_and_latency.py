"""Boards that reset when the port opens (boot=), and a USB adapter's latency (latency=16ms)."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import serial
from emulator_procs import EmulatorProcess

import emulator
from emulator.model import BoardModel
from emulator.options import OptionError, parse_fault, parse_query
from fap_console.protocol import ReadIn, SetServo

Start = Callable[..., EmulatorProcess]
BYTE = 10 / 9600


class Clock:
    """A board's clock the test moves by hand."""

    def __init__(self) -> None:
        self.now = 0.0

    def __call__(self) -> float:
        return self.now


def _exchange_at(port: serial.SerialBase, clock: Clock, at: float, request: bytes) -> bytes:
    """Write `request` at `at`, then read what has arrived by one second later."""
    clock.now = at
    port.write(request)
    clock.now = at + 1.0
    return port.read(16)


# -- fapemu:// (virtual time) ----------------------------------------------------------------
def test_fapemu_boot_is_deaf_after_each_open_and_forgets_its_values(board_name: str) -> None:
    clock = Clock()
    board = emulator.get_board(board_name, clock=clock)
    port = serial.serial_for_url(f"fapemu://{board_name}?boot=300&baud=0", timeout=0)
    # Sent during the boot: dropped, never answered (not even late).
    assert _exchange_at(port, clock, 0.299, SetServo(1, 0x50).encode()) == b""
    assert _exchange_at(port, clock, 1.3, SetServo(1, 0x50).encode()) == SetServo(1, 0x50).encode()
    assert board.commanded[0] == 0x50
    port.close()
    clock.now = 5.0
    port = serial.serial_for_url(f"fapemu://{board_name}", timeout=0)  # each open reboots
    assert _exchange_at(port, clock, 5.2, ReadIn(0).encode()) == b""
    assert _exchange_at(port, clock, 5.3, ReadIn(0).encode()) == bytes([0x04, 0x00, 0xAA])
    status = board.status()
    assert status["counters"]["reboots"] == 2
    assert status["counters"]["boot_dropped"] == 6
    port.close()


def test_without_boot_an_open_keeps_the_board_as_it_was(board_name: str) -> None:
    clock = Clock()
    board = emulator.get_board(board_name, clock=clock)
    port = serial.serial_for_url(f"fapemu://{board_name}?baud=0", timeout=0)
    assert _exchange_at(port, clock, 0.0, SetServo(1, 0x50).encode()) == SetServo(1, 0x50).encode()
    port.close()
    port = serial.serial_for_url(f"fapemu://{board_name}", timeout=0)
    assert _exchange_at(port, clock, 2.0, ReadIn(0).encode()) == bytes([0x04, 0x50, 0xAA])
    assert board.status()["counters"]["reboots"] == 0
    port.close()


def test_a_request_straddling_the_end_of_the_boot_loses_its_first_bytes() -> None:
    m = BoardModel(parse_query("boot=2"))  # 9600 baud: a byte takes 1.04 ms
    m.reboot(0.0)
    m.write(SetServo(1, 7).encode(), 0.0)  # bytes land at 1.04, 2.08 and 3.13 ms
    assert m.read(1.0) == bytes([0xFF, 0xFD, 0xAA])  # the tail is one bad frame
    assert m.counters["boot_dropped"] == 1


def test_fapemu_latency_in_milliseconds_delays_every_reply(board_name: str) -> None:
    clock = Clock()
    emulator.get_board(board_name, clock=clock)
    port = serial.serial_for_url(
        f"fapemu://{board_name}?baud=0&turnaround=0&latency=16ms", timeout=0
    )
    for start in (0.0, 1.0):
        clock.now = start
        port.write(ReadIn(0).encode())
        clock.now = start + 0.0159
        assert port.read(3) == b""
        clock.now = start + 0.0161
        assert port.read(3) == bytes([0x04, 0x00, 0xAA])
    port.close()


def test_latency_and_split_take_seconds_or_milliseconds() -> None:
    assert parse_fault("latency", "16ms") == pytest.approx(0.016)
    assert parse_fault("latency", "0.016s") == pytest.approx(0.016)
    assert parse_fault("split", "2ms") == pytest.approx(0.002)
    assert parse_fault("latency", "0") == 0  # nothing, in any unit
    with pytest.raises(OptionError, match=r"or milliseconds \(16ms\), got '16 fortnights'"):
        parse_fault("latency", "16 fortnights")
    with pytest.raises(OptionError, match="boot: at most 60000 ms"):
        parse_query("boot=90000")
    with pytest.raises(OptionError, match="boot: expected a whole number"):
        parse_query("boot=1.5")


# -- fap-emulator --pty (real time) ----------------------------------------------------------
def _serve(start: Start, path: Path, *options: str) -> EmulatorProcess:
    emu = start("--pty", str(path), *options)
    device = emu.line()  # printed once the link is in place
    assert os.path.realpath(path) == device
    return emu


def _first_answer(port: serial.SerialBase, request: bytes, within: float) -> tuple[bytes, float]:
    """Send `request` every 50 ms until the board answers: (answer, seconds it took).

    (No reset_input_buffer() here: on a pty the emulator takes a flush for an open.)
    """
    start = time.monotonic()
    while time.monotonic() - start < within:
        port.write(request)
        answer = port.read(3)
        if answer:
            return answer, time.monotonic() - start
    raise AssertionError(f"no answer within {within} s")


@pytest.mark.pty
def test_pty_boot_is_deaf_after_each_open(start_emulator: Start, tmp_path: Path) -> None:
    link = tmp_path / "board"
    emu = _serve(start_emulator, link, "--baud", "0", "--boot-ms", "400")
    opened = time.monotonic()
    with serial.Serial(str(link), timeout=0.05) as p:
        answer, _ = _first_answer(p, SetServo(1, 0x50).encode(), 5)
        assert time.monotonic() - opened >= 0.4
        assert answer == SetServo(1, 0x50).encode()
    opened = time.monotonic()
    with serial.Serial(str(link), timeout=0.05) as p:
        answer, _ = _first_answer(p, ReadIn(0).encode(), 5)
        assert time.monotonic() - opened >= 0.4
        assert answer == bytes([0x04, 0x00, 0xAA])  # rebooted: the 0x50 is gone
        # Power-up (when the emulator started) and one per open.
        assert " boot=400ms reboots=3 client=yes" in emu.control("status")


@pytest.mark.pty
def test_pty_latency_fault_from_stdin_in_milliseconds(
    start_emulator: Start, tmp_path: Path
) -> None:
    link = tmp_path / "board"
    emu = _serve(start_emulator, link, "--baud", "0")

    def round_trip(port: serial.SerialBase) -> float:
        start = time.monotonic()
        port.write(ReadIn(0).encode())
        assert port.read(3) == bytes([0x04, 0x00, 0xAA])
        return time.monotonic() - start

    with serial.Serial(str(link), timeout=2) as p:
        round_trip(p)  # the board answers before the fault
        assert emu.control("fault latency 16ms") == "fault latency 16ms"
        # Milliseconds, not seconds: every reply within the 2 s read timeout, none before
        # 16 ms. (No difference from the plain trip: a loaded machine's plain trip took
        # 7.5 ms and its slow one 16.7, and a latency timer holds a reply *until* 16 ms.)
        slow = min(round_trip(p) for _ in range(5))
    assert slow >= 0.016
