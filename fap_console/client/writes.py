"""Servo writes (latest value wins), re-sends of unconfirmed ones, read-back polls, the next frame.

Rules kept here:
- at most one queued write per servo (or one 0x05 for servos 1-3), its value
  read at send time; a value already on the wire is not queued again;
- while armed and not SAFETY PILOT, an unconfirmed write that is still the
  latest value is sent again (one per timeout); a refused one never is (the
  failsafe's frames go again by the safety table's own rules);
- polling never builds a backlog: a poll goes only once the last one is answered;
- a poll that falls due while the operator drives (a write of theirs went out in the
  last DRIVING s and the board took it) waits for the gap just after a write's echo,
  at most POLL_HOLD s: at window 1 a key that comes while a poll is on the wire waits
  for its round trip (the 0x06's 10 bytes, 10.4 ms at 9600 baud), and just after a
  key is when the next one is least likely. A poll is moved, never dropped: the
  read-backs are at most a period and POLL_HOLD old. A refusal (0xFE: the safety
  pilot has the aircraft) ends the driving at once, so their sticks' read-backs keep
  the poll rate.

`Writes` is a part the core owns: it holds the commanded values, the fast-write
and polling settings, and changes the scheduler's write and poll queues through
the Scheduler's methods; what it needs of the rest (armed, control, the link) the
core passes in.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from ..protocol import SERVO_COUNT, FastRead, FastWrite, ReadIn, Request, SetServo
from .matching import Matcher, is_write, servos_of
from .scheduler import FAST, Origin, Outgoing, Scheduler, write_frame

DRIVING = 0.3
"""Seconds after an operator's write goes out during which they count as driving: keys
up to this far apart never find a poll on the wire (the bench's come 60-140 ms apart,
a held key's repeats about 33 ms)."""
POLL_HOLD = 0.3
"""The longest a poll that fell due while the operator drives waits for the gap after a
write's echo: the read-backs are never older than a poll period and this (0.4 s at 10
Hz). No shorter than DRIVING, or a held poll would go just as a key at that pace comes."""


class Writes:
    """The latest value per servo, and the frames that carry it (see the module docstring)."""

    def __init__(self, sched: Scheduler, matcher: Matcher, poll_hz: float, polling: bool) -> None:
        self._sched = sched
        self._matcher = matcher
        self._poll_hz = poll_hz
        self._commanded: list[int | None] = [None] * SERVO_COUNT
        self.fast_write = False
        """Servo 1-3 changes go out as one 0x05 frame (set with `set_fast_write`)."""
        self.polling = polling
        """Read-back polling on (set with `set_polling`)."""
        self._next_poll = -math.inf
        self._driving_until = -math.inf
        self._gap = False
        """A write of the operator's was just echoed and nothing went since: the next
        `schedule_poll` sends a due poll however they drive."""

    @property
    def commanded(self) -> list[int | None]:
        """The latest value asked of each servo (a copy)."""
        return list(self._commanded)

    # -- what is commanded ------------------------------------------------------------
    def command(self, servo: int, value: int) -> None:
        """Servo 1-4 is to go to `value` (the caller checked it may): queued, latest wins."""
        self._commanded[servo - 1] = value
        key = FAST if self.fast_write and servo <= 3 else servo
        wanted = write_frame(key, self._commanded)
        if wanted is not None and wanted == self._in_flight_write(key):
            # The frame already on the wire carries exactly this: nothing newer to send.
            self._sched.unqueue_write(key)
        else:
            self._sched.queue_write(key)

    def failsafe(self, values: Sequence[int]) -> None:
        """A new failsafe debt: the failsafe values are what the console stands behind."""
        self._commanded[:] = list(values)

    def adopt(self, i: int, value: int) -> None:
        """Servo index `i` holds `value` by the board's word (a hand-back): commanded now."""
        self._commanded[i] = value

    def commanded_by(self, frame: SetServo | FastWrite, fast_write: bool | None) -> None:
        """A write that went out (a recorded one) commands its values; `fast_write` what it
        shows of fast write (None: nothing)."""
        if isinstance(frame, SetServo):
            self._commanded[frame.servo - 1] = frame.value
        else:
            self._commanded[:3] = list(frame.values)
        if fast_write is not None:
            self.fast_write = fast_write

    def set_fast_write(self, on: bool) -> bool:
        """Fast write on or off (the queued writes follow); True if it changed."""
        if on == self.fast_write:
            return False
        self.fast_write = on
        queued = self._sched.writes
        if on and any(k in queued for k in (1, 2, 3)):
            for k in (1, 2, 3):
                self._sched.unqueue_write(k)
            self._sched.queue_write(FAST)
        elif not on and FAST in queued:
            self._sched.unqueue_write(FAST)
            for k in (1, 2, 3):
                self._sched.queue_write(k)
        return True

    # -- polls --------------------------------------------------------------------------
    def set_polling(self, on: bool, now: float) -> bool:
        """Polling on or off; True if it changed."""
        if not on:
            # A poll queued but not yet sent is stale once polling is off; after a
            # failsafe on close it would be the last frame on the wire.
            self._sched.clear_polls()
        if on == self.polling:
            return False
        self.polling = on
        self._next_poll = now
        return True

    def poll_due(self) -> float:
        """When the next poll goes at the latest (inf with polling off): when it is due,
        or if it fell due while the operator drives, when its wait for an echo ends."""
        if not self.polling or self._poll_hz <= 0:
            return math.inf
        due = self._next_poll
        if self._gap or due >= self._driving_until:
            return due
        return due + POLL_HOLD

    def on_wire(self, out: Outgoing, now: float) -> None:
        """`out` went on the wire at `now`: an operator's write means they are driving."""
        self._gap = False
        if out.origin is Origin.WRITE:
            self._driving_until = now + DRIVING

    def answered(self, out: Outgoing, refused: bool) -> None:
        """`out`'s reply came: after a write's echo, the gap for a poll; a write `refused`
        by the board (any error answer) ends the driving."""
        if out.origin is not Origin.WRITE:
            return
        if refused:
            self._driving_until = -math.inf
        else:
            self._gap = True

    def poll_from(self, now: float) -> None:
        """The link came up: the next poll is due now."""
        self._next_poll = now

    def read_once(self) -> None:
        """One read-back now: 0x06 for servos 1-3 and 0x04 for servo 4."""
        if not self._sched.has_polls:
            self._queue_poll()

    def _queue_poll(self) -> None:
        frames: list[Request] = [FastRead(), ReadIn(SERVO_COUNT - 1)]
        self._sched.add_polls([Outgoing(Origin.POLL, f, f.encode()) for f in frames])

    def schedule_poll(self, now: float) -> None:
        """Queue a poll when one is due (`poll_due`) and the last one is answered. Called
        by every service: the first after a write's answer is that write's gap."""
        hz = self._poll_hz
        due = self.poll_due()
        self._gap = False
        if not self.polling or hz <= 0 or now < due:
            return
        if self._sched.has_polls or any(
            p.out.origin is Origin.POLL for p in self._matcher.in_flight
        ):
            return  # the last poll is still out: polling never builds a backlog
        self._queue_poll()
        period = 1.0 / hz
        self._next_poll = (
            self._next_poll + period if self._next_poll + period > now else now + period
        )

    # -- the next frame -------------------------------------------------------------------
    def next_frame(
        self,
        now: float,
        armed: bool,
        probe: Callable[[float], Outgoing | None],
        failsafe_only: bool = False,
        owed: bool = False,
    ) -> Outgoing | None:
        """The next frame: only failsafe frames (`failsafe_only`), or while the failsafe
        is owed failsafe frames and reads, else by priority; armed, a `probe` when
        nothing else waits."""
        if failsafe_only:
            return self._sched.take_failsafe()
        if owed:
            out = self._sched.take_failsafe_or_read()
        else:
            out = self._sched.next(self._build_write if armed else None)
        if out is None and armed and not owed:
            out = probe(now)
        if out is not None:
            sync = self._matcher.sync_for(out, now)
            if sync is not None:
                # Its reply could not be told from a late one: sync first (matching.py).
                self._sched.put_back(out)
                return sync
        return out

    def _build_write(self, key: int) -> Outgoing | None:
        frame = write_frame(key, self._commanded)
        if frame is None:
            return None
        return Outgoing(Origin.WRITE, frame, frame.encode())

    def _in_flight_write(self, key: int) -> Request | None:
        """The newest write for slot `key` on the wire, if any."""
        for p in reversed(self._matcher.in_flight):
            f = p.out.frame
            if key == FAST and isinstance(f, FastWrite):
                return f
            if key != FAST and isinstance(f, SetServo) and f.servo == key:
                return f
        return None

    def resend(self, out: Outgoing) -> None:
        """Queue `out` again (the caller checked it may: armed, not SAFETY PILOT, the link
        up) if it is a write of ours still carrying the latest value.

        The scheduler builds it from the commanded value at send time (latest value
        wins), one per timeout, until an echo, a change, a disarm, STOP or link loss.
        """
        frame = out.frame
        if out.origin is not Origin.WRITE or not is_write(frame):
            return  # the failsafe's unpaid frames go again by the safety table's rules
        values = [frame.value] if isinstance(frame, SetServo) else list(frame.values)
        for i, value in zip(servos_of(frame), values, strict=True):
            if self._commanded[i] != value:
                continue  # changed since: the newer value is queued or on the wire already
            key = FAST if self.fast_write and i < 3 else i + 1
            wanted = write_frame(key, self._commanded)
            if wanted is not None and wanted != self._in_flight_write(key):
                self._sched.queue_write(key)
