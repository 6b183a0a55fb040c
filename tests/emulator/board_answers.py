"""The board's error replies as bytes, one request-and-reply over a serial port, and the
answers every transport of the emulator must give in MANUAL."""

from __future__ import annotations

import serial

from fap_console.protocol import FastRead, FastWrite, ReadIn, SetServo

FD = bytes([0xFF, 0xFD, 0xAA])
"""Checksum error."""
FE = bytes([0xFF, 0xFE, 0xAA])
"""Refused: the safety pilot has control (MANUAL)."""
FF = bytes([0xFF, 0xFF, 0xAA])
"""General error."""


def exchange(port: serial.SerialBase, request: bytes, size: int) -> bytes:
    port.write(request)
    return port.read(size)


def check_manual_answers(port: serial.SerialBase) -> None:
    """A board in MANUAL with sticks 11,22,33,44 refuses every write and reads the sticks."""
    for servo in range(1, 5):
        assert exchange(port, SetServo(servo, 0x3A).encode(), 3) == FE
    assert exchange(port, FastWrite((1, 2, 3)).encode(), 3) == FE
    for index, stick in enumerate((11, 22, 33, 44)):
        assert exchange(port, ReadIn(index).encode(), 3) == bytes([0x04, stick, 0xAA])
    assert exchange(port, FastRead().encode(), 5) == bytes([0x06, 11, 22, 33, 0xAA])
