"""Matching replies to requests: the request window, deadlines, the quiet guard, late replies.

The board answers in order, but a reply can be lost, corrupted or late (after
its request was given up). A 0x04 reply does not say which servo it is for, and
an error frame says nothing of what it answers, so a late reply must never be
taken for a later request's answer; nor may a fresh answer be taken for a late
one (a board that answers would be shown as silent). By time:
- a request that timed out stays a candidate for a late reply while its *late
  window* is open: the guard time after its timeout (two reply frames +
  turnaround, longer once late echoes have been seen), from the last stray bytes;
- a reply that fits a candidate whose window is open is LATE, unless it also fits
  the oldest request in flight (a failsafe sent in the guard) and this board has
  never answered late and the reply came no sooner than that request's own could:
  then it is that request's answer; otherwise it is the answer of the request in
  flight that it fits: an echo names its servo and value (one that equals a later
  write in flight means the replies before it were lost), anything else answers
  the oldest request;
- an echo that equals an expired write and nothing in flight is that write's late
  reply however late (within LATE_HORIZON); only such exact echoes teach how late
  this board's replies come (an error frame cannot be pinned to its request);
- a 0xFE answers servo commands only (the board refuses nothing else), so it is
  never taken for a read's answer;
- after a timeout nothing goes out until the guard is over (the core lets a
  failsafe a person asked for through: its echo names servo and value), then,
  before the next read (whose reply could be a late one's twin), a sync read of
  the other kind goes out; only its own kind of reply answers it, and as the board
  answers in order, once it is in no late reply can still be on its way.

`Matcher` holds the window and decides; it returns outcomes (`Matched`, `Late`,
`Unmatched`) as values and never calls out: the core acts on them.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TypeGuard

from ..protocol import (
    ErrorCode,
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
from .scheduler import Origin, Outgoing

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


def fits(request: Request | None, reply: Reply) -> bool:
    """Could `reply` be the answer to `request` (None: raw bytes, anything answers)? An error
    frame answers anything, but 0xFE only a servo command (the spec's safety pilot error)."""
    if request is None:
        return True
    if isinstance(reply, ErrorReply):
        return reply.kind is not ErrorCode.SAFETY_PILOT or is_write(request)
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


def reply_length(frame: Request | None) -> int:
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
    heard: bool = False
    """Bytes came while it was in flight (answers to others, late ones): the board is
    not silent, even if this one times out."""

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
    echo_of: Pending | None = None
    """The timed-out request this reply is the exact echo of (its servo and value)."""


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
        self.last_stray = -math.inf
        """When bytes last came that answered nothing in flight (late, unmatched,
        garbage): a slow board's late replies keep the guard up while they come."""
        self._last_expiry: float | None = None
        """When the last request timed out, until a reply is matched again."""
        self._expired: deque[tuple[Pending, float]] = deque(maxlen=LATE_MEMORY)
        """(request, when it timed out) of requests whose replies may still come,
        oldest first, in this order."""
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
        wire = (len(out.data) + reply_length(out.frame)) * 10 / baud
        return REPLY_MARGIN + WIRE_FACTOR * wire * (ahead + 1)

    def guarding(self, now: float) -> bool:
        """In the quiet guard after a timeout: nothing but an urgent failsafe goes out."""
        if self._guard_from is None:
            return False
        if now < max(self._guard_from, self.last_stray) + self.guard_time():
            return True
        self._guard_from = None
        return False

    def _rather_late(self, p: Pending, now: float) -> bool:
        """A reply that fits both `p` (in flight, sent in a guard: a failsafe a person
        asked for) and a request that just timed out: is it that one's late reply? Only
        if this board's replies have come late before, or it came too soon to be `p`'s
        (before `p` and its reply could cross the wire)."""
        wire = (len(p.out.data) + reply_length(p.out.frame)) * 10 / self.baud if self.baud else 0
        return bool(self._lateness) or now - p.sent_at < wire

    def _window_open(self, timed_out_at: float, now: float) -> bool:
        """Can a reply now still be the late reply of a request that timed out then?"""
        return now < max(timed_out_at, self.last_stray) + self.guard_time()

    def send(self, out: Outgoing, now: float) -> None:
        """`out` goes on the wire now: into the window with its deadline."""
        timeout = out.timeout
        if timeout is None:
            timeout = self.auto_timeout(out, ahead=len(self.in_flight))
        self.in_flight.append(Pending(out, now, now + timeout, alone=not self.in_flight))

    def written(self, outs: Sequence[Outgoing], now: float) -> None:
        """`outs`, in the window since `send`, reached the port only `now`: their waits
        start now (a link thread descheduled between deciding and writing would count its
        own stall against the board, and a replay, which has only the write's time,
        would wait longer than it did)."""
        ids = {id(o) for o in outs}
        for p in self.in_flight:
            if id(p.out) in ids and now > p.sent_at:
                p.deadline += now - p.sent_at
                p.sent_at = now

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
        self._expired.append((p, now))
        return not p.heard

    def received(self, now: float) -> None:
        """Bytes came: the board is not silent to what is in flight."""
        for p in self.in_flight:
            p.heard = True
        if self._last_expiry is not None:
            self._episode_rx = True

    def stray(self, now: float) -> None:
        """Bytes came that answered nothing in flight: the line is not quiet yet."""
        self.last_stray = now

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
    def match(self, reply: Reply, now: float) -> Outcome:
        """What `reply` is (module docstring); a Matched one is taken out of the window."""
        flight = self.in_flight
        if isinstance(reply, ServoEcho | FastWriteEcho):
            exact = self._find_expired(reply, now, exact=True)
            if exact is not None and self._window_open(self._expired[exact][1], now):
                return self._late(reply, now, exact)
            for i, p in enumerate(flight):
                if is_write(p.out.frame) and echo_of(p.out.frame) == reply:
                    lost = tuple(flight.popleft() for _ in range(i))
                    return self._matched(flight.popleft(), lost)
            if exact is not None:
                return self._late(reply, now, exact)
        elif flight and flight[0].out.origin is Origin.SYNC and isinstance(reply, ErrorReply):
            # A sync is answered by its own kind of reply only: an error frame could be late.
            return self._late(reply, now, self._find_expired(reply, now))
        candidate = self._find_expired(reply, now)
        oldest = flight[0] if flight and fits(flight[0].out.frame, reply) else None
        if candidate is not None and (oldest is None or self._rather_late(oldest, now)):
            return self._late(reply, now, candidate)
        if oldest is not None:
            # For an echo: the oldest write's, wrong (a board or line fault; the fixed
            # checksum cannot catch a damaged value byte).
            return self._matched(flight.popleft())
        if self._since_expiry(now) is not None:
            return self._late(reply, now, None)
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

    def _find_expired(self, reply: Reply, now: float, exact: bool = False) -> int | None:
        """Index of the oldest timed-out request `reply` can be the late answer to: its
        exact echo (`exact`; within LATE_HORIZON), else one it fits whose window is open."""
        for i, (p, when) in enumerate(self._expired):
            frame = p.out.frame
            if exact:
                if is_write(frame) and echo_of(frame) == reply and now - when <= LATE_HORIZON:
                    return i
            elif fits(frame, reply) and self._window_open(when, now):
                return i
        return None

    def _late(self, reply: Reply, now: float, i: int | None) -> Late:
        """A late reply, to the `i`th timed-out request if known. An exact echo's lateness
        lengthens the guard after later timeouts (only it is known to be that late)."""
        if i is None:
            return Late(self._since_expiry(now))
        p, when = self._expired[i]
        for _ in range(i + 1):  # in order: the ones before it will not answer now
            self._expired.popleft()
        lateness = now - when
        exact = is_write(p.out.frame) and echo_of(p.out.frame) == reply
        if exact:
            self._lateness.append(lateness)
        return Late(lateness, p if exact else None)
