"""`fap-emulator --tcp` in a subprocess, reached with pyserial's socket:// handler."""

from __future__ import annotations

from collections.abc import Callable

import serial
from board_answers import exchange
from emulator_procs import EmulatorProcess

from fap_console.protocol import FastRead, ReadIn, SetServo

Start = Callable[..., EmulatorProcess]


def client_name(port: serial.SerialBase) -> str:
    host, port_number = port._socket.getsockname()[:2]  # pyserial's socket:// keeps it here
    return f"client {host}:{port_number}"


def test_serves_one_client_then_the_next(start_emulator: Start) -> None:
    emu = start_emulator("--tcp", "127.0.0.1:0", "--baud", "0")
    url = emu.line()
    assert url.startswith("socket://127.0.0.1:") and not url.endswith(":0")
    first = serial.serial_for_url(url, timeout=2)
    assert exchange(first, SetServo(1, 0x21).encode(), 3) == SetServo(1, 0x21).encode()
    assert emu.err_line() == f"{client_name(first)} connected"
    second = serial.serial_for_url(url, timeout=0.3)
    # The second client waits while the first is connected...
    assert exchange(second, ReadIn(0).encode(), 3) == b""
    assert exchange(first, FastRead().encode(), 5) == bytes([0x06, 0x21, 0, 0, 0xAA])
    first_name = client_name(first)
    first.close()
    assert emu.err_line() == f"{first_name} disconnected"
    # ...and is served once the first has gone, by the same board; what it sent
    # while it waited is thrown away, not answered late.
    assert emu.err_line() == f"{client_name(second)} connected"
    assert emu.err_line() == f"{client_name(second)}: discarded 3 bytes sent while it waited"
    assert second.read(3) == b""
    second.timeout = 5
    assert exchange(second, ReadIn(0).encode(), 3) == bytes([0x04, 0x21, 0xAA])
    assert emu.control("mode manual") == "mode manual"
    assert exchange(second, SetServo(1, 1).encode(), 3) == bytes([0xFF, 0xFE, 0xAA])
    second.close()
    emu.proc.terminate()
    assert emu.wait() == 0


def test_a_command_that_timed_out_while_waiting_is_never_applied(start_emulator: Start) -> None:
    """A `send 3 200` that gave up in the queue must not move the throttle later."""
    emu = start_emulator("--tcp", "127.0.0.1:0", "--baud", "0")
    url = emu.line()
    first = serial.serial_for_url(url, timeout=2)
    assert exchange(first, SetServo(3, 10).encode(), 3) == SetServo(3, 10).encode()
    waiting = serial.serial_for_url(url, timeout=0.2)
    assert exchange(waiting, SetServo(3, 200).encode(), 3) == b""
    waiting_name = client_name(waiting)
    waiting.close()
    first.close()
    lines = [emu.err_line() for _ in range(5)]
    assert lines[2:] == [
        f"{waiting_name} connected",
        f"{waiting_name}: discarded 3 bytes sent while it waited",
        f"{waiting_name} disconnected",
    ]
    with serial.serial_for_url(url, timeout=2) as third:
        assert exchange(third, ReadIn(2).encode(), 3) == bytes([0x04, 10, 0xAA])
    assert emu.control("quit") == "quit"
    assert emu.wait() == 0


def test_python_dash_m_emulator_serves_tcp(start_emulator: Start) -> None:
    emu = start_emulator("--tcp", ":0", "--mode", "manual", "--rc", "9,9,9,9", module=True)
    url = emu.line()
    with serial.serial_for_url(url, timeout=2) as p:
        assert exchange(p, ReadIn(2).encode(), 3) == bytes([0x04, 9, 0xAA])
    assert emu.control("quit") == "quit"
    assert emu.wait() == 0


def test_a_busy_port_is_a_one_line_error(start_emulator: Start) -> None:
    emu = start_emulator("--tcp", "127.0.0.1:0")
    port = emu.line().rsplit(":", 1)[1]
    other = start_emulator("--tcp", f"127.0.0.1:{port}")
    assert other.wait() == 1
    assert "cannot serve on 127.0.0.1:" in other.err_line()


def test_status_says_whether_a_client_is_connected(start_emulator: Start) -> None:
    emu = start_emulator("--tcp", "127.0.0.1:0", "--baud", "0")
    url = emu.line()
    assert " client=no" in emu.control("status")
    with serial.serial_for_url(url, timeout=2) as p:
        assert exchange(p, ReadIn(0).encode(), 3) == bytes([0x04, 0, 0xAA])
        assert " client=yes" in emu.control("status")
    emu.err_line(), emu.err_line()  # connected, disconnected
    assert " client=no" in emu.control("status")
