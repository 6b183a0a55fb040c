"""Frames as values: one frozen dataclass per request and per reply, with encoders.

Requests travel console -> board, replies board -> console. Constructors check
their fields, so a frame that exists can always be encoded; a bad argument is a
local mistake and raises ValueError (h11's split: misuse raises here, bad bytes
from the peer never do - see decoder.py).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TypeGuard

from .checksum import FIXED_AA, ChecksumPolicy
from .codes import FAST_SERVOS, SERVO_COUNT, Command, ErrorCode, frame_length


def _is_int(x: object) -> TypeGuard[int]:
    # bool is an int to Python, but True is never a servo value the user meant.
    return isinstance(x, int) and not isinstance(x, bool)


def _checked(value: object, what: str) -> int:
    """`value` itself once it is known to be a value 0-255."""
    _check_value(value, what)
    assert isinstance(value, int)  # _check_value raised otherwise
    return value


def _check_value(value: object, what: str = "value") -> None:
    if not _is_int(value) or not 0 <= value <= 255:
        raise ValueError(f"{what} must be an integer 0-255, got {value!r}")


def _check_servo(servo: int) -> None:
    if not _is_int(servo) or not 1 <= servo <= SERVO_COUNT:
        raise ValueError(f"servo must be an integer 1-{SERVO_COUNT}, got {servo!r}")


def _triple(values: object) -> tuple[int, int, int]:
    """`values` as a checked 3-tuple (any sequence of three values 0-255 is accepted)."""
    if isinstance(values, bytes) and len(values) == FAST_SERVOS:
        # Every byte is 0-255 already: the decoder's fast path needs no checks.
        return (values[0], values[1], values[2])
    if not isinstance(values, Iterable):
        raise ValueError(f"fast frames carry {FAST_SERVOS} values, got {values!r}")
    try:
        items: tuple[object, ...] = tuple(values)
    except TypeError:
        raise ValueError(f"fast frames carry {FAST_SERVOS} values, got {values!r}") from None
    if len(items) != FAST_SERVOS:
        raise ValueError(f"fast frames carry {FAST_SERVOS} values, got {len(items)}: {values!r}")
    a, b, c = (_checked(v, f"servo {i} value") for i, v in enumerate(items, start=1))
    return (a, b, c)


def _frame(body: bytes, checksum: ChecksumPolicy) -> bytes:
    return body + bytes([checksum.compute(body)])


# --- requests (console -> board) -------------------------------------------------


@dataclass(frozen=True)
class SetServo:
    """`0x00..0x03 VALUE CK`: set servo 1-4 to VALUE; the board echoes it."""

    servo: int
    value: int

    def __post_init__(self) -> None:
        _check_servo(self.servo)
        _check_value(self.value)

    def encode(self, checksum: ChecksumPolicy = FIXED_AA) -> bytes:
        return _frame(bytes([self.servo - 1, self.value]), checksum)


@dataclass(frozen=True)
class ReadIn:
    """`0x04 INDEX CK`: read servo INDEX+1's value (INDEX 0-3 on the wire)."""

    index: int

    def __post_init__(self) -> None:
        if not _is_int(self.index) or not 0 <= self.index < SERVO_COUNT:
            raise ValueError(
                f"read-in index must be an integer 0-{SERVO_COUNT - 1}, got {self.index!r}"
            )

    @classmethod
    def of_servo(cls, servo: int) -> ReadIn:
        """The read-in request for servo 1-4 (INDEX = servo - 1)."""
        _check_servo(servo)
        return cls(servo - 1)

    @property
    def servo(self) -> int:
        """The servo (1-4) this request reads."""
        return self.index + 1

    def encode(self, checksum: ChecksumPolicy = FIXED_AA) -> bytes:
        return _frame(bytes([Command.READ_IN, self.index]), checksum)


@dataclass(frozen=True)
class FastWrite:
    """`0x05 S1 S2 S3 CK`: set servos 1-3 in one frame; the board echoes it."""

    values: tuple[int, int, int]

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", _triple(self.values))

    def encode(self, checksum: ChecksumPolicy = FIXED_AA) -> bytes:
        return _frame(bytes([Command.FAST_WRITE, *self.values]), checksum)


@dataclass(frozen=True)
class FastRead:
    """`0x06 0x00 0x00 0x00 CK`: read servos 1-3; the board ignores the middle bytes."""

    def encode(self, checksum: ChecksumPolicy = FIXED_AA) -> bytes:
        return _frame(bytes([Command.FAST_READ, 0, 0, 0]), checksum)


@dataclass(frozen=True)
class InvalidRequest:
    """A well-framed request the board cannot serve (unknown command, read index > 3).

    Only the board's decoder produces it; the board answers it with a general
    error. `raw` is the whole frame as received.
    """

    raw: bytes

    def __post_init__(self) -> None:
        raw = self.raw
        if not isinstance(raw, bytes | bytearray) or not raw or len(raw) != frame_length(raw[0]):
            raise ValueError(f"an invalid request is a whole frame as received, got {raw!r}")
        object.__setattr__(self, "raw", bytes(raw))

    def encode(self, checksum: ChecksumPolicy = FIXED_AA) -> bytes:
        return self.raw


Request = SetServo | ReadIn | FastWrite | FastRead
"""A request the console can build and the board can serve."""

# --- replies (board -> console) --------------------------------------------------


@dataclass(frozen=True)
class ServoEcho:
    """`0x00..0x03 VALUE CK`: the board's byte-for-byte echo of a SetServo."""

    servo: int
    value: int

    def __post_init__(self) -> None:
        _check_servo(self.servo)
        _check_value(self.value)

    def encode(self, checksum: ChecksumPolicy = FIXED_AA) -> bytes:
        return _frame(bytes([self.servo - 1, self.value]), checksum)


@dataclass(frozen=True)
class ReadInReply:
    """`0x04 VALUE CK`: the answer to a ReadIn (which servo is known only by order)."""

    value: int

    def __post_init__(self) -> None:
        _check_value(self.value)

    def encode(self, checksum: ChecksumPolicy = FIXED_AA) -> bytes:
        return _frame(bytes([Command.READ_IN, self.value]), checksum)


@dataclass(frozen=True)
class FastWriteEcho:
    """`0x05 S1 S2 S3 CK`: the board's byte-for-byte echo of a FastWrite."""

    values: tuple[int, int, int]

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", _triple(self.values))

    def encode(self, checksum: ChecksumPolicy = FIXED_AA) -> bytes:
        return _frame(bytes([Command.FAST_WRITE, *self.values]), checksum)


@dataclass(frozen=True)
class FastReadReply:
    """`0x06 V1 V2 V3 CK`: the answer to a FastRead, servos 1-3."""

    values: tuple[int, int, int]

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", _triple(self.values))

    def encode(self, checksum: ChecksumPolicy = FIXED_AA) -> bytes:
        return _frame(bytes([Command.FAST_READ, *self.values]), checksum)


@dataclass(frozen=True)
class ErrorReply:
    """`0xFF CODE CK`: the board refused the last request.

    `code` is kept as an int so a code this console does not know yet is still
    shown (as "unknown error (0x..)") instead of being dropped as garbage.
    """

    code: int

    def __post_init__(self) -> None:
        _check_value(self.code, "error code")

    @property
    def kind(self) -> ErrorCode | None:
        try:
            return ErrorCode(self.code)
        except ValueError:
            return None

    @property
    def label(self) -> str:
        kind = self.kind
        return kind.label if kind is not None else f"unknown error (0x{self.code:02X})"

    def encode(self, checksum: ChecksumPolicy = FIXED_AA) -> bytes:
        return _frame(bytes([Command.ERROR, self.code]), checksum)


Reply = ServoEcho | ReadInReply | FastWriteEcho | FastReadReply | ErrorReply
"""A frame the board sends."""


def echo_of(request: SetServo | FastWrite) -> ServoEcho | FastWriteEcho:
    """The echo a healthy board sends back for a write request."""
    if isinstance(request, SetServo):
        return ServoEcho(request.servo, request.value)
    if isinstance(request, FastWrite):
        return FastWriteEcho(request.values)
    raise TypeError(f"only SetServo and FastWrite are echoed, got {request!r}")
