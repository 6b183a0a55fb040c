"""Streaming decoders: feed bytes from the wire in any chunks, get frames out.

One decoder per direction: `ReplyDecoder` for the console (board -> console),
`RequestDecoder` for the board (console -> board). Both share one resync rule:
a false start (a byte that cannot begin a frame, or a candidate whose checksum
byte is wrong) is skipped ONE byte at a time and the search starts again at the
next byte, so a real frame hidden inside the false one is never lost (the
lesson of rust-mavlink #225 / node-mavlink #3).

Consecutive skipped bytes are one run, reported as one `Skipped` event when the
run ends: when a frame follows it, when it reaches MAX_RUN bytes, or at
`flush()`. So the events depend only on the bytes, never on how they were cut
into chunks, and a caller counting runs counts the same on a fast or slow link.
A caller that sees an idle gap with bytes pending calls `flush()`.

Bytes from the wire never make a decoder raise; every byte fed ends up in a
frame, in a `Skipped` run, or in `pending`.
"""

from __future__ import annotations

from dataclasses import dataclass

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


Event = Request | InvalidRequest | Reply | Skipped

_SHORTEST = 3
"""Bytes in the shortest frame."""

MAX_RUN = 256
"""A skipped run is reported in pieces of at most this many bytes, so a stream
of pure garbage is still reported and memory stays bounded."""

_CACHE_MAX = 4096
"""Decoded 3-byte frames remembered per decoder (real traffic uses a few dozen)."""


class _StreamDecoder:
    """Shared buffering and resync; subclasses say what starts and what parses."""

    _LENGTHS: bytes
    """Frame length for each possible first byte; 0 = cannot start a frame."""

    def __init__(self, checksum: ChecksumPolicy = FIXED_AA) -> None:
        self._checksum = checksum
        self._buf = bytearray()
        self._run = bytearray()
        # Most traffic is a few distinct 3-byte frames: remembering them turns
        # decoding into one dict lookup (and frames are frozen, so sharing is safe).
        self._cache: dict[bytes, Event] = {}

    def _parse(self, frame: bytes) -> Event:
        """The event for a complete frame whose checksum is right."""
        raise NotImplementedError

    @property
    def pending(self) -> int:
        """Bytes held back: a partial frame plus a skipped run not yet reported."""
        return len(self._buf) + len(self._run)

    @property
    def wanted(self) -> int:
        """Bytes still to come before `feed` can return an event: fed fewer, in any chunks,
        it returns none. (A caller may hold bytes back until it has this many.)"""
        buf = self._buf
        if not buf:
            return _SHORTEST
        # What is held starts a frame, which waits for its last byte; or (under the
        # shortest frame's length, where nothing is looked at yet) a byte that starts
        # none, which waits for as many bytes as the shortest frame has.
        return (self._LENGTHS[buf[0]] or _SHORTEST) - len(buf)

    def feed(self, data: bytes) -> list[Event]:
        """Add bytes from the wire; return every event they complete, in order."""
        buf, run = self._buf, self._run
        if not buf and not run and len(data) == _SHORTEST:
            # A whole short frame seen before, and nothing held: what a console writes,
            # and what a caller holding bytes back until `wanted` feeds. One lookup.
            frame = self._cache.get(bytes(data))
            if frame is not None:
                return [frame]
        out: list[Event] = []
        buf += data
        if len(buf) < _SHORTEST:
            # A serial read at 9600 baud mostly returns one byte. No frame can end
            # yet, and a skipped run is reported only when it ends, so deciding
            # about these bytes with the next ones gives the same events.
            return out
        lengths, cache, compute = self._LENGTHS, self._cache, self._checksum.compute
        n, i = len(buf), 0
        while i < n:
            length = lengths[buf[i]]
            if length:
                end = i + length
                if end > n:
                    break  # a partial frame: wait for the rest
                cand = bytes(buf[i:end])
                frame = cache.get(cand)
                if frame is None and cand[-1] == compute(cand[:-1]):
                    frame = self._parse(cand)
                    if length == 3 and len(cache) < _CACHE_MAX:
                        cache[cand] = frame
                if frame is not None:
                    if run:
                        out.append(Skipped(bytes(run)))
                        run.clear()
                    out.append(frame)
                    i = end
                    continue
            # A false start: skip this one byte only, then look again.
            run.append(buf[i])
            i += 1
            if len(run) == MAX_RUN:
                out.append(Skipped(bytes(run)))
                run.clear()
        del buf[:i]
        return out

    def flush(self) -> list[Event]:
        """Declare everything pending one skipped run (e.g. after an idle gap); return it.

        The partial frame is given up whole, even if a shorter frame could be
        read inside it: at an idle gap the run is what callers answer or count.
        """
        if not self._run and not self._buf:
            return []
        data = bytes(self._run) + bytes(self._buf)
        self._run.clear()
        self._buf.clear()
        return [Skipped(data[i : i + MAX_RUN]) for i in range(0, len(data), MAX_RUN)]


class ReplyDecoder(_StreamDecoder):
    """Decodes what the board sends: echoes, read replies and error frames.

    Only 0x00-0x06 and 0xFF can start a reply; any other byte is skipped at once.
    """

    _LENGTHS = bytes(
        frame_length(b) if b <= Command.FAST_READ or b == Command.ERROR else 0 for b in range(256)
    )

    def _parse(self, frame: bytes) -> Event:
        first = frame[0]
        if first < SERVO_COUNT:
            return ServoEcho(first + 1, frame[1])
        if first == Command.READ_IN:
            return ReadInReply(frame[1])
        if first == Command.FAST_WRITE:
            return FastWriteEcho((frame[1], frame[2], frame[3]))
        if first == Command.FAST_READ:
            return FastReadReply((frame[1], frame[2], frame[3]))
        return ErrorReply(frame[1])


class RequestDecoder(_StreamDecoder):
    """Decodes what the console sends, as the board's firmware sees it.

    Every byte can start a request (an unknown command is a 3-byte frame the
    board answers with a general error), so a false start here is always a
    checksum failure.
    """

    _LENGTHS = bytes(frame_length(b) for b in range(256))

    def _parse(self, frame: bytes) -> Event:
        first = frame[0]
        if first < SERVO_COUNT:
            return SetServo(first + 1, frame[1])
        if first == Command.READ_IN and frame[1] < SERVO_COUNT:
            return ReadIn(frame[1])
        if first == Command.FAST_WRITE:
            return FastWrite((frame[1], frame[2], frame[3]))
        if first == Command.FAST_READ:
            return FastRead()  # the board ignores the three middle bytes
        return InvalidRequest(frame)
