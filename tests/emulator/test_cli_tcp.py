"""`fap-emulator --tcp` in a subprocess, reached with pyserial's socket:// handler."""

from __future__ import annotations

from collections.abc import Callable

import serial
from emulator_procs import EmulatorProcess

from fap_console.protocol import FastRead, ReadIn, SetServo

Start = Callable[..., EmulatorProcess]


def exchange(port: serial.SerialBase, request: bytes, size: int) -> bytes:
    port.write(request)
    return port.read(size)


def test_serves_one_client_then_the_next(start_emulator: Start) -> None:
    emu = start_emulator("--tcp", "127.0.0.1:0", "--baud", "0")
    url = emu.line()
    assert url.startswith("socket://127.0.0.1:") and not url.endswith(":0")
    first = serial.serial_for_url(url, timeout=2)
    assert exchange(first, SetServo(1, 0x21).encode(), 3) == SetServo(1, 0x21).encode()
    second = serial.serial_for_url(url, timeout=0.3)
    # The second client waits while the first is connected...
    assert exchange(second, ReadIn(0).encode(), 3) == b""
    assert exchange(first, FastRead().encode(), 5) == bytes([0x06, 0x21, 0, 0, 0xAA])
    first.close()
    # ...and is served once the first has gone, by the same board.
    second.timeout = 5
    assert second.read(3) == bytes([0x04, 0x21, 0xAA])
    assert emu.control("mode manual") == "mode manual"
    assert exchange(second, SetServo(1, 1).encode(), 3) == bytes([0xFF, 0xFE, 0xAA])
    second.close()
    emu.proc.terminate()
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
