"""Matching replies to requests: the request window, deadlines, the quiet guard, late replies.

The board answers in order, but a reply can be lost, corrupted or late (after
its request was given up). A 0x04 reply does not say which servo it is for, so
the client never lets a late reply answer a later request:
- a reply that cannot answer the oldest request in flight (a read reply while a
  write is oldest) is UNMATCHED and consumes nothing;
- an echo names its servo and value: one that equals a later write in flight
  means the replies before it were lost (those fail at once), one that equals a
  write that timed out is that write's late reply (LATE);
- after a timeout nothing but failsafe is sent until the line has been quiet
  for a guard (two reply frames + turnaround, longer once late replies have
  been seen), and what arrives meanwhile is counted as late, not matched;
- then, before the next read (whose reply could be mistaken for a late one), a
  sync read of the other kind goes out (0x06 before a 0x04, 0x04 before a
  0x06); only its own kind of reply answers it, and as the board answers in
  order, once it is in no late reply can still be on its way.

`Matcher` holds the window and decides; it returns outcomes (`Matched`, `Late`,
`Unmatched`) as values and never calls out: the core acts on them.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field
from typing import TypeGuard

from ..protocol import (
    ErrorReply,
    FastRead,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
    ReadIn,
    ReadInReply,
    Reply,
    Request,
    RequestDecoder,
    ServoEcho,
    SetServo,
    echo_of,
)
from ..scheduler import Origin, Outgoing

REPLY_MARGIN = 0.25
"""Seconds added to every reply deadline: USB-serial latency timers, OS
scheduling and the board's turnaround. A healthy board is far inside it; a
silent one is still reported well within a second."""

WIRE_FACTOR = 3.0
"""Round trips of wire time allowed per request ahead in the window."""

GUARD_TURNAROUND = 0.05
"""Seconds of the post-timeout guard beyond two reply-frame times: the board's
turnaround, USB-serial latency timers (16 ms on FTDI) and OS scheduling, so a
reply that was only just late lands inside the guard. Also the guard at baud 0."""

GUARD_LATE_FACTOR = 1.5
"""Once late replies have been seen, the guard also covers this many times the
latest lateness (seconds after the timeout) among the last few."""

MAX_GUARD = 1.0
"""The guard never holds the next request longer than this (seconds of quiet)."""

LATE_HORIZON = 3.0
"""Seconds after a timeout in which a stray reply is taken for its late reply;
a board silent for longer than that is taken to be silent, not slow (no more syncs)."""

LATE_MEMORY = 8
"""Requests that timed out whose replies may still come, and how late recent late
replies were: this many of each are remembered."""

SKIPPED_SHOWN = 16
"""Skipped bytes quoted in a corrupted-reply message."""


def parse_raw(data: bytes) -> Request | None:
    """The request `data` encodes, or None if it is no single valid request."""
    events = RequestDecoder().feed(data)
    if len(events) == 1 and isinstance(events[0], SetServo | ReadIn | FastWrite | FastRead):
        return events[0]
    return None


def fits(request: Request, reply: Reply) -> bool:
    """Could `reply` be the answer to `request`? (An error frame answers anything.)"""
    if isinstance(reply, ErrorReply):
        return True
    if isinstance(request, SetServo):
        return isinstance(reply, ServoEcho)
    if isinstance(request, FastWrite):
        return isinstance(reply, FastWriteEcho)
    if isinstance(request, ReadIn):
        return isinstance(reply, ReadInReply)
    return isinstance(reply, FastReadReply)


def is_write(frame: Request | None) -> TypeGuard[SetServo | FastWrite]:
    return isinstance(frame, SetServo | FastWrite)


def servos_of(frame: Request | None) -> list[int]:
    """Indexes of the servos a write sets."""
    if isinstance(frame, SetServo):
        return [frame.servo - 1]
    if isinstance(frame, FastWrite):
        return list(range(len(frame.values)))
    return []


def _reply_length(frame: Request | None) -> int:
    return 5 if isinstance(frame, FastWrite | FastRead) else 3


@dataclass(eq=False)
class Pending:
    """A request on the wire."""

    out: Outgoing
    sent_at: float
    deadline: float
    skipped: int = 0
    """Bytes that came while this was the oldest request and made no frame."""
    skipped_head: bytes = b""
    """The first SKIPPED_SHOWN of them, for the message."""
    garbage: list[tuple[float, bytes]] = field(default_factory=list)
    """(wall time, bytes) of those runs, not yet reported: garbage if a good reply
    follows, else one corrupted reply (reported once, never as both)."""
    alone: bool = False
    """Nothing else was in flight when it went out: its round trip is the wire's plus
    the board's and the adapter's delays (what the latency advisor compares)."""

    def add_skipped(self, wall: float, data: bytes) -> None:
        room = SKIPPED_SHOWN - len(self.skipped_head)
        self.skipped += len(data)
        if room > 0:
            self.skipped_head += data[:room]
        self.garbage.append((wall, data))


@dataclass(frozen=True)
class Matched:
    """`reply` answers `pending` (taken out of the window); `lost` got no reply, in order."""

    pending: Pending
    lost: tuple[Pending, ...] = ()


@dataclass(frozen=True)
class Late:
    """A reply to a request that already timed out: counted, never matched."""

    lateness: float | None
    """Seconds after the timeout of the request it most likely answers (None: unknown)."""


@dataclass(frozen=True)
class Unmatched:
    """A reply that answers nothing in flight; `oldest` is the request it does not answer."""

    oldest: Pending | None


Outcome = Matched | Late | Unmatched


class Matcher:
    """The request window and everything matching remembers; decides, never acts."""

    def __init__(self, baud: int) -> None:
        self.baud = baud
        self.in_flight: deque[Pending] = deque()
        self.reset()

    def reset(self) -> None:
        """A new link: nothing late can come over it."""
        self._guard_from: float | None = None
        """When the last timeout started the quiet guard (None: no guard)."""
        self.last_rx = -math.inf
        self._last_expiry: float | None = None
        """When the last request timed out, until a reply is matched again."""
        self._expired: deque[tuple[Request | None, float]] = deque(maxlen=LATE_MEMORY)
        """(request, when) of requests that timed out, oldest first: their
        replies may still come, in this order."""
        self._lateness: deque[float] = deque(maxlen=LATE_MEMORY)
        self._sync_due = False
        """A request (not a sync) timed out and no reply has been matched since."""
        self._episode_start = -math.inf
        """When the first of the timeouts since the last matched reply happened."""
        self._episode_rx = False
        """Bytes came in since then (late replies): syncs go on past LATE_HORIZON."""

    # -- deadlines and the guard --------------------------------------------------------
    def guard_time(self) -> float:
        """Seconds of quiet line wanted after a timeout before the next request goes out."""
        baud = self.baud
        frames = 2 * 5 * 10 / baud if baud > 0 else 0.0  # two of the longest reply
        late = max(self._lateness, default=0.0) * GUARD_LATE_FACTOR
        return min(MAX_GUARD, frames + GUARD_TURNAROUND + late)

    def auto_timeout(self, out: Outgoing, ahead: int = 0) -> float:
        """Seconds to wait for the reply: wire time at the baud, a few round trips, a margin."""
        baud = self.baud
        if baud <= 0:
            return REPLY_MARGIN
        wire = (len(out.data) + _reply_length(out.frame)) * 10 / baud
        return REPLY_MARGIN + WIRE_FACTOR * wire * (ahead + 1)

    def guarding(self, now: float) -> bool:
        if self._guard_from is None:
            return False
        if now < max(self._guard_from, self.last_rx) + self.guard_time():
            return True
        self._guard_from = None
        return False

    def send(self, out: Outgoing, now: float) -> None:
        """`out` goes on the wire now: into the window with its deadline."""
        timeout = out.timeout
        if timeout is None:
            timeout = self.auto_timeout(out, ahead=len(self.in_flight))
        self.in_flight.append(Pending(out, now, now + timeout, alone=not self.in_flight))

    def expired(self, now: float) -> Pending | None:
        """The oldest request whose deadline passed, taken out of the window."""
        if self.in_flight and self.in_flight[0].deadline <= now:
            return self.in_flight.popleft()
        return None

    def timed_out(self, p: Pending, now: float) -> bool:
        """Note `p`'s timeout (its reply may still come); True if the board was silent."""
        if self._last_expiry is None:
            self._episode_start = now
        self._guard_from = self._last_expiry = now
        self._sync_due = p.out.origin is not Origin.SYNC
        if p.skipped:
            return False  # the board answered (badly): not a silent board, no late reply
        self._expired.append((p.out.frame, now))
        return True

    def received(self, now: float) -> None:
        self.last_rx = now
        if self._last_expiry is not None:
            self._episode_rx = True

    def sync_for(self, out: Outgoing, now: float) -> Outgoing | None:
        """The sync read to send before `out`, if its reply could be taken for a late one."""
        if (
            self._sync_due
            and (self._episode_rx or now - self._episode_start <= LATE_HORIZON)
            and not is_write(out.frame)
        ):
            frame: Request = ReadIn(0) if isinstance(out.frame, FastRead) else FastRead()
            return Outgoing(Origin.SYNC, frame, frame.encode())
        return None

    # -- replies ------------------------------------------------------------------------
    def match(self, reply: Reply, now: float, guarding: bool) -> Outcome:
        """What `reply` is (module docstring); a Matched one is taken out of the window."""
        flight = self.in_flight
        if isinstance(reply, ServoEcho | FastWriteEcho):
            for i, p in enumerate(flight):
                if is_write(p.out.frame) and echo_of(p.out.frame) == reply:
                    lost = tuple(flight.popleft() for _ in range(i))
                    return self._matched(flight.popleft(), lost)
            if guarding or self._find_expired(reply) is not None:
                return self._late(reply, now)
            if flight and (flight[0].out.frame is None or fits(flight[0].out.frame, reply)):
                # The oldest write's echo, wrong: a board or line fault (the
                # fixed checksum cannot catch a damaged value byte).
                return self._matched(flight.popleft())
        elif guarding or (
            flight and flight[0].out.origin is Origin.SYNC and isinstance(reply, ErrorReply)
        ):
            # A sync is answered by its own kind of reply only: an error frame could be late.
            return self._late(reply, now)
        elif flight and (flight[0].out.frame is None or fits(flight[0].out.frame, reply)):
            return self._matched(flight.popleft())
        if self._since_expiry(now) is not None:
            return self._late(reply, now)
        return Unmatched(flight[0] if flight else None)

    def _matched(self, p: Pending, lost: tuple[Pending, ...] = ()) -> Matched:
        # The board answers in order: nothing sent before `p` can still answer.
        self._last_expiry = None
        self._expired.clear()
        self._sync_due = self._episode_rx = False
        return Matched(p, lost)

    def _since_expiry(self, now: float) -> float | None:
        """Seconds since the last timeout, if a reply now can still be its late one."""
        if self._last_expiry is None or now - self._last_expiry > LATE_HORIZON:
            return None
        return now - self._last_expiry

    def _find_expired(self, reply: Reply) -> int | None:
        """Index of the oldest timed-out request `reply` can be the late answer to."""
        for i, (frame, _) in enumerate(self._expired):
            if isinstance(reply, ServoEcho | FastWriteEcho):
                if is_write(frame) and echo_of(frame) == reply:
                    return i
            elif frame is None or fits(frame, reply):
                return i
        return None

    def _late(self, reply: Reply, now: float) -> Late:
        """How late it was (from the request it most likely answers, in order)
        lengthens the guard after later timeouts."""
        i = self._find_expired(reply)
        if i is not None:
            lateness: float | None = now - self._expired[i][1]
            for _ in range(i + 1):  # in order: the ones before it will not answer now
                self._expired.popleft()
        else:
            lateness = self._since_expiry(now)
        if lateness is not None:
            self._lateness.append(lateness)
        return Late(lateness)
