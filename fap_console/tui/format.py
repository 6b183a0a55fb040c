"""Plain-text formatting shared by the panes: clock times, hex, decoded frames, values."""

from __future__ import annotations

import time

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
    ServoRange,
    SetServo,
    Skipped,
)
from ..protocol import Event as FrameEvent


def clock_time(t: float, *, millis: bool = True) -> str:
    """`HH:MM:SS.mmm` in local time for a unix timestamp (the client's wall clock)."""
    if not millis:
        return time.strftime("%H:%M:%S", time.localtime(int(t // 1)))
    # Round to the millisecond first: 12:00:00.9996 is 12:00:01.000, not 12:00:00.000.
    whole, ms = divmod(round(t * 1000), 1000)
    return time.strftime("%H:%M:%S", time.localtime(whole)) + f".{ms:03d}"


def value_text(value: int | None) -> str:
    """A servo value as the panes show it, `---` when unknown."""
    return "---" if value is None else f"{value:3d}"


def angle_text(value: int | None, servo_range: ServoRange) -> str:
    """Degrees for a servo value, e.g. `50.1°`, or `--.-°` when unknown."""
    if value is None:
        return "  --.-°"
    return f"{servo_range.angle(value):6.1f}°"


def describe_frame(frame: FrameEvent | None) -> str:
    """One short phrase naming what a decoded frame means."""
    match frame:
        case None:
            return ""
        case SetServo(servo=s, value=v):
            return f"set servo {s} = {v}"
        case ServoEcho(servo=s, value=v):
            return f"echo servo {s} = {v}"
        case ReadIn(index=i):
            return f"read servo {i + 1}"
        case ReadInReply(value=v):
            return f"read-in = {v}"
        case FastWrite(values=vs):
            return "fast write " + " ".join(str(v) for v in vs)
        case FastWriteEcho(values=vs):
            return "echo fast write " + " ".join(str(v) for v in vs)
        case FastRead():
            return "fast read"
        case FastReadReply(values=vs):
            return "fast read = " + " ".join(str(v) for v in vs)
        case ErrorReply() as err:
            return f"error: {err.label}"
        case InvalidRequest():
            return "invalid request"
        case Skipped(data=d):
            return f"skipped {len(d)} byte{'s' if len(d) != 1 else ''}"
    return type(frame).__name__


def shorten(text: str, aliases: tuple[tuple[str, str], ...]) -> str:
    """`text` with long names (a port URL and its query) replaced by what the screen calls them."""
    for long, short in aliases:
        text = text.replace(long, short)
    return text


def millis_text(seconds: float | None) -> str:
    """A duration in milliseconds for the status line, `--` when unknown."""
    return "--" if seconds is None else f"{seconds * 1000:.1f} ms"
