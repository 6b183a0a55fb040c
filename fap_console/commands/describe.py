"""Frames in words, for people: "set servo 1 (rudder) to 128 (50.1°)", "safety pilot (0xFE)"."""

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
            return "fast read servos 1-3"
        case InvalidRequest(raw=raw):
            return f"invalid request {hexs(raw)} (unknown command or read index)"
        case ServoEcho(servo=s, value=v):
            return f"echo {servo_name(config, s)} {value_text(config, s, v)}"
        case ReadInReply(value=v):
            if isinstance(request, ReadIn):
                s = request.servo
                return f"read reply {servo_name(config, s)} = {value_text(config, s, v)}"
            return f"read reply {v}"
        case FastWriteEcho(values=vs):
            return f"fast write echo {_triple(config, vs)}"
        case FastReadReply(values=vs):
            return f"fast read reply {_triple(config, vs)}"
        case ErrorReply():
            return f"board error: {frame.label}"
        case Skipped(data=data):
            return f"skipped {len(data)} byte{'s' if len(data) != 1 else ''} (no frame)"
    return repr(frame)


def frame_hex(data: bytes) -> str:
    """Bytes as the board spec writes them, for messages: "00 28 AA"."""
    return data.hex(" ").upper()


def reply_word(frame: object) -> str:
    """What came back, in words and bytes: "echo of servo 1 = 40 (00 28 AA)"."""
    if isinstance(frame, ErrorReply):
        return f"{frame.label} ({frame_hex(frame.encode())})"
    if isinstance(frame, ServoEcho):
        return f"echo of servo {frame.servo} = {frame.value} ({frame_hex(frame.encode())})"
    if isinstance(frame, FastWriteEcho):
        values = ", ".join(map(str, frame.values))
        return f"fast write echo {values} ({frame_hex(frame.encode())})"
    if isinstance(frame, ReadInReply):
        return f"read reply {frame.value} ({frame_hex(frame.encode())})"
    if isinstance(frame, FastReadReply):
        values = ", ".join(map(str, frame.values))
        return f"fast read reply {values} ({frame_hex(frame.encode())})"
    return "an unexpected frame"


def request_word(frame: object) -> str:
    """A request in words and bytes: "servo 1 = 128 (00 80 AA)"."""
    if isinstance(frame, SetServo):
        text = f"servo {frame.servo} = {frame.value}"
    elif isinstance(frame, FastWrite):
        text = "fast write " + ", ".join(map(str, frame.values))
    elif isinstance(frame, ReadIn):
        text = f"read servo {frame.servo}"
    elif isinstance(frame, FastRead):
        text = "fast read"
    else:
        return "a request"
    return f"{text} ({frame_hex(frame.encode())})"


def mismatch_text(error: object) -> str:
    """An EchoMismatch in words, never class names: "sent ..., got echo of servo 1 = 40 (...)"."""
    sent = getattr(error, "sent", None)
    received = getattr(error, "received", None)
    return f"sent {request_word(sent)}, got {reply_word(received)}"
