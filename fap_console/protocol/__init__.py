"""Sans-I/O core of the interface board protocol: codes, frames, decoders, angles.

Pure by rule: no I/O, threads, clocks, asyncio, serial or textual here, so the
console and the emulator can both use it in their two roles.
"""

from .angles import ServoRange
from .checksum import FIXED_AA, ChecksumPolicy, FixedChecksum
from .codes import FAST_SERVOS, SERVO_COUNT, Command, ErrorCode, frame_length
from .decoder import MAX_RUN, Event, ReplyDecoder, RequestDecoder, Skipped
from .frames import (
    ErrorReply,
    FastRead,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
    InvalidRequest,
    ReadIn,
    ReadInReply,
    Reply,
    Request,
    ServoEcho,
    SetServo,
    echo_of,
)

__all__ = [
    "FAST_SERVOS",
    "FIXED_AA",
    "MAX_RUN",
    "SERVO_COUNT",
    "ChecksumPolicy",
    "Command",
    "ErrorCode",
    "ErrorReply",
    "Event",
    "FastRead",
    "FastReadReply",
    "FastWrite",
    "FastWriteEcho",
    "FixedChecksum",
    "InvalidRequest",
    "ReadIn",
    "ReadInReply",
    "Reply",
    "ReplyDecoder",
    "Request",
    "RequestDecoder",
    "ServoEcho",
    "ServoRange",
    "SetServo",
    "Skipped",
    "echo_of",
    "frame_length",
]
