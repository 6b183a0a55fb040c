"""Frames in plain words and hex, the one wording every message uses: "echo of servo 1 = 40".

Config-free: servo numbers and raw values only (names and angles are the
commands' business, built on top of these). Never a class name, never raises
for any frame or decoder event.
"""

from __future__ import annotations

from .decoder import Event, Skipped
from .frames import (
    ErrorReply,
    FastRead,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
    InvalidRequest,
    ReadIn,
    ReadInReply,
    ServoEcho,
    SetServo,
)

_ENCODABLE = (
    SetServo,
    ReadIn,
    FastWrite,
    FastRead,
    InvalidRequest,
    ServoEcho,
    ReadInReply,
    FastWriteEcho,
    FastReadReply,
)
"""Frames shown with their bytes (not ErrorReply: see `with_hex`)."""

UNKNOWN_FRAME = "an unexpected frame"
"""The words for anything that is not a frame or decoder event (a caller's mistake)."""


def frame_hex(data: bytes) -> str:
    """Bytes as the board spec writes them: "00 28 AA"."""
    return data.hex(" ").upper()


def _values(values: tuple[int, ...]) -> str:
    return ", ".join(map(str, values))


def request_words(frame: object) -> str:
    """A request: "servo 1 = 128", "read servo 2", "fast write 1, 2, 3", "fast read"."""
    match frame:
        case SetServo(servo=s, value=v):
            return f"servo {s} = {v}"
        case ReadIn():
            return f"read servo {frame.servo}"
        case FastWrite(values=vs):
            return f"fast write {_values(vs)}"
        case FastRead():
            return "fast read"
        case InvalidRequest():
            return "invalid request"
    return UNKNOWN_FRAME


def reply_words(frame: object) -> str:
    """A reply: "echo of servo 1 = 40", "read reply 51", "safety pilot (0xFE)"."""
    match frame:
        case ServoEcho(servo=s, value=v):
            return f"echo of servo {s} = {v}"
        case ReadInReply(value=v):
            return f"read reply {v}"
        case FastWriteEcho(values=vs):
            return f"fast write echo {_values(vs)}"
        case FastReadReply(values=vs):
            return f"fast read reply {_values(vs)}"
        case ErrorReply():
            return frame.label
    return UNKNOWN_FRAME


def skipped_words(count: int) -> str:
    """A run of bytes that made no frame: "skipped 1 byte", "skipped 3 bytes"."""
    return f"skipped {count} byte{'s' if count != 1 else ''}"


def frame_words(event: Event | object) -> str:
    """Any decoder event in words: a request, a reply, or a skipped run."""
    if isinstance(event, Skipped):
        return skipped_words(len(event.data))
    words = request_words(event)
    return words if words != UNKNOWN_FRAME else reply_words(event)


def with_hex(words: str, frame: object) -> str:
    """`words` and the frame's bytes: "echo of servo 1 = 40 (00 28 AA)".

    An error reply's words come alone: its label already names the only byte
    that varies ("safety pilot (0xFE)"), so "(FF FE AA)" would add nothing.
    """
    if isinstance(frame, Skipped):
        return f"{words} ({frame_hex(frame.data)})"
    if isinstance(frame, _ENCODABLE):
        return f"{words} ({frame_hex(frame.encode())})"
    return words


def reply_text(frame: object) -> str:
    """What came back, in words and bytes: "echo of servo 1 = 40 (00 28 AA)"."""
    return with_hex(reply_words(frame), frame)


def request_text(frame: object) -> str:
    """A request in words and bytes: "servo 1 = 128 (00 80 AA)"."""
    return with_hex(request_words(frame), frame)


def mismatch_words(sent: object, received: object) -> str:
    """A write and the wrong answer to it: "sent servo 2 = 9 (01 09 AA), got echo of ... (...)"."""
    return f"sent {request_text(sent)}, got {reply_text(received)}"
