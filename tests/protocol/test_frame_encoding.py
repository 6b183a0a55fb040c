"""Frames encode to the spec's bytes, and refuse values the board cannot carry."""

from __future__ import annotations

from dataclasses import FrozenInstanceError

import pytest

from fap_console.protocol import (
    FIXED_AA,
    Command,
    ErrorCode,
    ErrorReply,
    FastRead,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
    FixedChecksum,
    InvalidRequest,
    ReadIn,
    ReadInReply,
    ReplyDecoder,
    RequestDecoder,
    ServoEcho,
    SetServo,
    echo_of,
    frame_length,
)

ENCODINGS = [
    (SetServo(1, 0x3A), "00 3A AA"),
    (SetServo(2, 0x80), "01 80 AA"),
    (SetServo(3, 0x00), "02 00 AA"),
    (SetServo(4, 0xFF), "03 FF AA"),
    (ReadIn(0), "04 00 AA"),
    (ReadIn(3), "04 03 AA"),
    (FastWrite((0x10, 0x80, 0x00)), "05 10 80 00 AA"),
    (FastRead(), "06 00 00 00 AA"),
    (ServoEcho(2, 0x80), "01 80 AA"),
    (ReadInReply(0x5C), "04 5C AA"),
    (FastWriteEcho((0x10, 0x80, 0x00)), "05 10 80 00 AA"),
    (FastReadReply((0x7F, 0x80, 0x00)), "06 7F 80 00 AA"),
    (ErrorReply(ErrorCode.GENERAL), "FF FF AA"),
    (ErrorReply(ErrorCode.SAFETY_PILOT), "FF FE AA"),
    (ErrorReply(ErrorCode.CHECKSUM), "FF FD AA"),
]


@pytest.mark.parametrize(("frame", "wire"), ENCODINGS, ids=[w for _, w in ENCODINGS])
def test_frame_encodes_to_the_spec_bytes(frame: object, wire: str) -> None:
    assert frame.encode() == bytes.fromhex(wire)  # type: ignore[attr-defined]


def test_codes_are_the_spec_bytes() -> None:
    assert [int(c) for c in Command] == [0x00, 0x01, 0x02, 0x03, 0x04, 0x05, 0x06, 0xFF]
    assert (ErrorCode.GENERAL, ErrorCode.SAFETY_PILOT, ErrorCode.CHECKSUM) == (0xFF, 0xFE, 0xFD)


def test_length_is_fixed_by_the_first_byte() -> None:
    # All 256 first bytes: 0x05 and 0x06 start 5-byte frames, every other byte a 3-byte one.
    lengths = {first: frame_length(first) for first in range(256)}
    assert {first for first, n in lengths.items() if n == 5} == {0x05, 0x06}
    assert {n for first, n in lengths.items() if first not in (0x05, 0x06)} == {3}


def test_write_echoes_are_byte_for_byte() -> None:
    write = SetServo(3, 0xAA)
    assert echo_of(write) == ServoEcho(3, 0xAA)
    assert echo_of(write).encode() == write.encode()
    fast = FastWrite([1, 2, 3])
    assert echo_of(fast).encode() == fast.encode()
    with pytest.raises(TypeError, match="only SetServo and FastWrite"):
        echo_of(ReadIn(0))  # type: ignore[arg-type]


def test_read_in_names_its_servo_both_ways() -> None:
    assert ReadIn(2).servo == 3
    assert ReadIn.of_servo(4) == ReadIn(3)
    with pytest.raises(ValueError, match="servo must be an integer 1-4, got 5"):
        ReadIn.of_servo(5)


def test_error_reply_names_known_and_unknown_codes() -> None:
    assert ErrorReply(0xFE).kind is ErrorCode.SAFETY_PILOT
    assert ErrorReply(0xFE).label == "safety pilot (0xFE)"
    assert ErrorReply(0xFF).label == "general error (0xFF)"
    assert ErrorReply(0xFD).label == "checksum (0xFD)"
    assert ErrorReply(0x42).kind is None
    assert ErrorReply(0x42).label == "unknown error (0x42)"


def test_fast_frames_keep_values_as_a_tuple() -> None:
    assert FastWrite([1, 2, 3]).values == (1, 2, 3)
    assert FastReadReply(b"\x01\x02\x03") == FastReadReply((1, 2, 3))


def test_frames_are_frozen() -> None:
    frame = SetServo(1, 2)
    with pytest.raises(FrozenInstanceError):
        frame.value = 3  # type: ignore[misc]


BAD = [
    (lambda: SetServo(0, 1), "servo must be an integer 1-4, got 0"),
    (lambda: SetServo(5, 1), "servo must be an integer 1-4, got 5"),
    (lambda: SetServo(True, 1), "servo must be an integer 1-4, got True"),
    (lambda: SetServo(1.0, 1), "servo must be an integer 1-4, got 1.0"),
    (lambda: SetServo(1, 256), "value must be an integer 0-255, got 256"),
    (lambda: SetServo(1, -1), "value must be an integer 0-255, got -1"),
    (lambda: SetServo(1, False), "value must be an integer 0-255, got False"),
    (lambda: SetServo(1, "7"), "value must be an integer 0-255, got '7'"),
    (lambda: ServoEcho(0, 1), "servo must be an integer 1-4"),
    (lambda: ReadIn(4), "read-in index must be an integer 0-3, got 4"),
    (lambda: ReadIn(-1), "read-in index must be an integer 0-3, got -1"),
    (lambda: ReadIn(True), "read-in index must be an integer 0-3, got True"),
    (lambda: ReadInReply(300), "value must be an integer 0-255, got 300"),
    (lambda: FastWrite((1, 2)), "fast frames carry 3 values, got 2"),
    (lambda: FastWrite((1, 2, 3, 4)), "fast frames carry 3 values, got 4"),
    (lambda: FastWrite(7), "fast frames carry 3 values, got 7"),
    (lambda: FastWrite((1, 256, 3)), "servo 2 value must be an integer 0-255, got 256"),
    (lambda: FastWrite((1, 2, True)), "servo 3 value must be an integer 0-255, got True"),
    (lambda: FastWriteEcho(b"\x01\x02"), "fast frames carry 3 values, got 2"),
    (lambda: FastReadReply((-1, 0, 0)), "servo 1 value must be an integer 0-255, got -1"),
    (lambda: ErrorReply(0x100), "error code must be an integer 0-255, got 256"),
    (lambda: InvalidRequest(b"\x07\x00"), "an invalid request is a whole frame"),
    (lambda: InvalidRequest(b""), "an invalid request is a whole frame"),
    (lambda: InvalidRequest("07 00 AA"), "an invalid request is a whole frame"),
    (lambda: FixedChecksum(0x1AA), "a checksum byte must be an integer 0-255, got 426"),
]


@pytest.mark.parametrize(("build", "message"), BAD, ids=[m for _, m in BAD])
def test_out_of_range_input_is_refused_with_a_clear_value_error(build, message: str) -> None:
    with pytest.raises(ValueError, match="^" + message.replace("(", r"\(")) as err:
        build()
    assert "\n" not in str(err.value)


class SumChecksum:
    """A stand-in for a real checksum: the low byte of the body's sum."""

    def compute(self, body: bytes) -> int:
        return sum(body) & 0xFF


def test_checksum_policy_plugs_in_without_touching_frames_or_decoders() -> None:
    policy = SumChecksum()
    request = FastWrite((0x10, 0x20, 0x30))
    wire = request.encode(policy)
    assert wire == bytes([0x05, 0x10, 0x20, 0x30, 0x65])
    assert RequestDecoder(policy).feed(wire) == [request]
    # The same bytes are a false start to a board that still expects 0xAA.
    assert RequestDecoder(FIXED_AA).feed(wire) == []
    reply = ServoEcho(1, 0x3A)
    assert ReplyDecoder(policy).feed(reply.encode(policy)) == [reply]
    assert reply.encode(policy) == bytes([0x00, 0x3A, 0x3A])
