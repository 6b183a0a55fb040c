"""Streaming decoders: feed bytes from the wire in any chunks, get frames out.

One decoder per direction: `ReplyDecoder` for the console (board -> console),
`RequestDecoder` for the board (console -> board). Both share one resync rule:
a false start (a byte that cannot begin a frame, or a candidate whose checksum
byte is wrong) is skipped ONE byte at a time and the search starts again at the
next byte, so a real frame hidden inside the false one is never lost (the
lesson of rust-mavlink #225 / node-mavlink #3). Consecutive skipped bytes are
reported as one `Skipped` event so callers can count and log them.

Bytes from the wire never make a decoder raise; every byte fed ends up in a
frame, in a `Skipped` run, or in `pending` (a partial frame still waiting).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Union

from .checksum import FIXED_AA, ChecksumPolicy
from .codes import SERVO_COUNT, Command, frame_length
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
)


@dataclass(frozen=True)
class Skipped:
    """A run of bytes that belonged to no frame (garbage or false starts)."""

    data: bytes


Event = Union[Request, InvalidRequest, Reply, Skipped]

MAX_RUN = 256
"""A skipped run longer than this is reported in pieces, so a stream of pure
garbage is still reported promptly and memory stays bounded."""


class _StreamDecoder:
    """Shared buffering and resync; subclasses say what starts and what parses."""

    def __init__(self, checksum: ChecksumPolicy = FIXED_AA) -> None:
        self._checksum = checksum
        self._buf = bytearray()
        self._run = bytearray()
        # 3-byte frames have only 256 values per command byte: decoding one is a
        # dict lookup keyed on the whole frame (checksum included), which keeps
        # the decoder far faster than the wire and returns shared frame objects.
        self._table3: dict[bytes, Event] = {}
        for first in range(256):
            if self._length(first) != 3:
                continue
            for value in range(256):
                body = bytes([first, value])
                frame = self._parse3(body)
                if frame is not None:
                    self._table3[body + bytes([checksum.compute(body)])] = frame

    # -- subclass hooks ------------------------------------------------------------
    def _length(self, first: int) -> int | None:
        raise NotImplementedError

    def _parse3(self, body: bytes) -> Event | None:
        raise NotImplementedError

    def _parse5(self, first: int, a: int, b: int, c: int) -> Event:
        raise NotImplementedError

    # -- public API ----------------------------------------------------------------
    @property
    def pending(self) -> int:
        """Bytes held back: a partial frame plus a skipped run not yet reported."""
        return len(self._buf) + len(self._run)

    def feed(self, data: bytes) -> list[Event]:
        """Add bytes from the wire; return every event they complete, in order."""
        buf = self._buf
        buf += data
        run = self._run
        out: list[Event] = []
        table3 = self._table3
        n = len(buf)
        i = 0
        while i < n:
            length = self._length(buf[i])
            if length is not None and n - i < length:
                break  # a partial frame: wait for more bytes
            frame: Event | None = None
            if length == 3:
                frame = table3.get(bytes(buf[i : i + 3]))
            elif length == 5:
                cand = buf[i : i + 5]
                if cand[4] == self._checksum.compute(bytes(cand[:4])):
                    frame = self._parse5(cand[0], cand[1], cand[2], cand[3])
            if frame is None:
                run.append(buf[i])
                i += 1
                if len(run) >= MAX_RUN:
                    out.append(Skipped(bytes(run)))
                    run.clear()
                continue
            if run:
                out.append(Skipped(bytes(run)))
                run.clear()
            out.append(frame)
            i += length  # type: ignore[operator]
        del buf[:i]
        if run and not buf:
            # Nothing left that could extend the run: report it now, not later.
            out.append(Skipped(bytes(run)))
            run.clear()
        return out

    def flush(self) -> list[Event]:
        """Declare everything pending garbage (e.g. after a silence); return it."""
        data = bytes(self._run) + bytes(self._buf)
        self._run.clear()
        self._buf.clear()
        return [Skipped(data)] if data else []


class ReplyDecoder(_StreamDecoder):
    """Decodes what the board sends: echoes, read replies and error frames."""

    _STARTS = frozenset(range(Command.FAST_READ + 1)) | {Command.ERROR}

    def _length(self, first: int) -> int | None:
        return frame_length(first) if first in self._STARTS else None

    def _parse3(self, body: bytes) -> Event | None:
        first, value = body
        if first < SERVO_COUNT:
            return ServoEcho(first + 1, value)
        if first == Command.READ_IN:
            return ReadInReply(value)
        if first == Command.ERROR:
            return ErrorReply(value)
        return None

    def _parse5(self, first: int, a: int, b: int, c: int) -> Event:
        if first == Command.FAST_WRITE:
            return FastWriteEcho((a, b, c))
        return FastReadReply((a, b, c))


class RequestDecoder(_StreamDecoder):
    """Decodes what the console sends, as the board's firmware sees it.

    Every byte can start a request (an unknown command is a 3-byte frame the
    board answers with a general error), so a false start here is always a
    checksum failure.
    """

    def _length(self, first: int) -> int | None:
        return frame_length(first)

    def _parse3(self, body: bytes) -> Event | None:
        first, value = body
        if first < SERVO_COUNT:
            return SetServo(first + 1, value)
        if first == Command.READ_IN and value < SERVO_COUNT:
            return ReadIn(value)
        return InvalidRequest(body + bytes([self._checksum.compute(body)]))

    def _parse5(self, first: int, a: int, b: int, c: int) -> Event:
        if first == Command.FAST_WRITE:
            return FastWrite((a, b, c))
        return FastRead()
