"""The fapemu:// pyserial handler: every command through serial_for_url, timeouts, named boards."""

from __future__ import annotations

import pytest
import serial

from fap_console.protocol import FastRead, FastWrite, ReadIn, SetServo

FD = bytes([0xFF, 0xFD, 0xAA])
FE = bytes([0xFF, 0xFE, 0xAA])
FF = bytes([0xFF, 0xFF, 0xAA])


def exchange(port: serial.SerialBase, request: bytes, size: int) -> bytes:
    port.write(request)
    return port.read(size)


@pytest.fixture
def fast_port():
    port = serial.serial_for_url("fapemu://?baud=0&rc=11,22,33,44", timeout=1)
    yield port
    port.close()


def test_every_command_in_auto(fast_port: serial.SerialBase) -> None:
    p = fast_port
    for servo in range(1, 5):
        req = SetServo(servo, 0x10 * servo).encode()
        assert exchange(p, req, 3) == req
    for index in range(4):
        assert exchange(p, ReadIn(index).encode(), 3) == bytes([0x04, 0x10 * (index + 1), 0xAA])
    req = FastWrite((7, 8, 9)).encode()
    assert exchange(p, req, 5) == req
    assert exchange(p, FastRead().encode(), 5) == bytes([0x06, 7, 8, 9, 0xAA])
    assert exchange(p, bytes([0x04, 0x04, 0xAA]), 3) == FF
    assert exchange(p, bytes([0x07, 0x00, 0xAA]), 3) == FF
    assert exchange(p, bytes([0x00, 0x3A, 0x00]), 3) == FD
    assert exchange(p, SetServo(1, 1).encode(), 3) == SetServo(1, 1).encode()


def test_every_command_in_manual() -> None:
    with serial.serial_for_url("fapemu://?mode=manual&baud=0&rc=11,22,33,44", timeout=1) as p:
        for servo in range(1, 5):
            assert exchange(p, SetServo(servo, 0x3A).encode(), 3) == FE
        assert exchange(p, FastWrite((1, 2, 3)).encode(), 3) == FE
        for index, stick in enumerate((11, 22, 33, 44)):
            assert exchange(p, ReadIn(index).encode(), 3) == bytes([0x04, stick, 0xAA])
        assert exchange(p, FastRead().encode(), 5) == bytes([0x06, 11, 22, 33, 0xAA])
        assert exchange(p, bytes([0x04, 0x09, 0xAA]), 3) == FF
        assert exchange(p, bytes([0xEE, 0x00, 0xAA]), 3) == FF
        assert exchange(p, bytes([0x05, 1, 2, 3, 0x00]), 3) == FD


def test_lone_bad_checksum_gets_exactly_one_error_and_the_next_request_is_served(
    fast_port: serial.SerialBase,
) -> None:
    p = fast_port
    p.write(bytes([0x00, 0x3A, 0x00]))
    assert p.read(3) == FD
    p.timeout = 0.05
    assert p.read(1) == b""
    p.timeout = 1
    assert exchange(p, SetServo(2, 5).encode(), 3) == SetServo(2, 5).encode()
