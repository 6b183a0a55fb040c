"""Command bytes and error codes of the interface board protocol.

Both enums follow the board spec (shared/spec/interface-board-protocol.txt,
sections "Serial Protocol" and "Error Codes"); the decisions where the spec is
loose are in docs/protocol.md.
"""

from __future__ import annotations

from enum import IntEnum


class Command(IntEnum):
    """First byte of a frame (spec: "The available commands")."""

    SERVO_1 = 0x00
    SERVO_2 = 0x01
    SERVO_3 = 0x02
    SERVO_4 = 0x03
    READ_IN = 0x04
    FAST_WRITE = 0x05
    FAST_READ = 0x06
    ERROR = 0xFF
    """Not a request: the first byte of every error reply (spec: "Error Codes")."""


class ErrorCode(IntEnum):
    """Second byte of an error reply `0xFF CODE CHECKSUM` (spec: "Error Codes")."""

    GENERAL = 0xFF
    SAFETY_PILOT = 0xFE
    CHECKSUM = 0xFD

    @property
    def label(self) -> str:
        """Human name with the code, as the console shows it: "safety pilot (0xFE)"."""
        return f"{_LABELS[self]} (0x{self.value:02X})"


_LABELS = {
    ErrorCode.GENERAL: "general error",
    ErrorCode.SAFETY_PILOT: "safety pilot",
    ErrorCode.CHECKSUM: "checksum",
}

SERVO_COUNT = 4
"""Servo outputs on the board; servos are numbered 1..4 in every API."""

FAST_SERVOS = 3
"""Servos carried by the 5-byte fast frames: rudder, elevator, throttle (1..3)."""

SERVO_COMMANDS = frozenset({Command.SERVO_1, Command.SERVO_2, Command.SERVO_3, Command.SERVO_4})

FIVE_BYTE_COMMANDS = frozenset({Command.FAST_WRITE, Command.FAST_READ})


def frame_length(first: int) -> int:
    """Length of a frame that starts with `first`: 5 for 0x05 and 0x06, else 3.

    Unknown command bytes are 3-byte frames too (docs/protocol.md, "Framing").
    """
    return 5 if first in FIVE_BYTE_COMMANDS else 3
