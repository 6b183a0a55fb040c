"""Frames in words with the config's names and angles: "set servo 1 (rudder) to 128 (50.1°)".

The plain, config-free words and hex are `fap_console.protocol.words`; this
module adds what only the config knows. `frame_hex` and `reply_word` are
re-exported from there for the commands that import them from here.
"""

from __future__ import annotations

from ..config import ConsoleConfig
from ..protocol import (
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
    Skipped,
)
from ..protocol import Event as FrameEvent
from ..protocol.words import frame_hex, frame_words, mismatch_words, reply_words, request_words
from ..protocol.words import reply_text as reply_word

__all__ = [
    "angle",
    "describe",
    "frame_hex",
    "hexs",
    "mismatch_text",
    "reply_word",
    "servo_name",
    "value_text",
]


def hexs(data: bytes) -> str:
    """Bytes as spaced hex: "00 80 aa"."""
    return data.hex(" ")


def servo_name(config: ConsoleConfig, servo: int) -> str:
    return f"servo {servo} ({config.servos[servo - 1].name})"


def value_text(config: ConsoleConfig, servo: int, value: int) -> str:
    angle = config.servos[servo - 1].range.angle(value)
    return f"{value} ({angle:.1f}°)"


def angle(config: ConsoleConfig, servo: int, value: int) -> float:
    return round(config.servos[servo - 1].range.angle(value), 2)


def _triple(config: ConsoleConfig, values: tuple[int, ...]) -> str:
    return ", ".join(
        f"{config.servos[i].name} {value_text(config, i + 1, v)}" for i, v in enumerate(values)
    )


def describe(frame: FrameEvent, config: ConsoleConfig, request: object = None) -> str:
    """One line for a decoded frame; `request` (what it answers) names a read reply's servo."""
    match frame:
        case SetServo(servo=s, value=v):
            return f"set {servo_name(config, s)} to {value_text(config, s, v)}"
        case ReadIn(index=i):
            return f"read {servo_name(config, i + 1)}"
        case FastWrite(values=vs):
            return f"fast write {_triple(config, vs)}"
        case FastRead():
            return f"{request_words(frame)} servos 1-3"
        case InvalidRequest(raw=raw):
            return f"{request_words(frame)} {hexs(raw)} (unknown command or read index)"
        case ServoEcho(servo=s, value=v):
            return f"echo {servo_name(config, s)} {value_text(config, s, v)}"
        case ReadInReply(value=v):
            if isinstance(request, ReadIn):
                s = request.servo
                return f"read reply {servo_name(config, s)} = {value_text(config, s, v)}"
            return reply_words(frame)
        case FastWriteEcho(values=vs):
            return f"fast write echo {_triple(config, vs)}"
        case FastReadReply(values=vs):
            return f"fast read reply {_triple(config, vs)}"
        case ErrorReply():
            return f"board error: {reply_words(frame)}"
        case Skipped():
            return f"{frame_words(frame)} (no frame)"
    return frame_words(frame)


def mismatch_text(error: object) -> str:
    """An EchoMismatch in words, never class names: "sent ..., got echo of servo 1 = 40 (...)"."""
    return mismatch_words(getattr(error, "sent", None), getattr(error, "received", None))
