"""Servo writes (latest value wins), re-sends of unconfirmed ones, read-back polls, the next frame.

Rules kept here:
- at most one queued write per servo (or one 0x05 for servos 1-3), its value
  read at send time; a value already on the wire is not queued again;
- while armed and not SAFETY PILOT, an unconfirmed write that is still the
  latest value is sent again (one per timeout); a refused one never is (the
  failsafe's frames go again by the safety table's own rules);
- polling never builds a backlog: a poll goes only once the last one is answered.
The queues themselves are the Scheduler's, changed only through its methods.
"""

from __future__ import annotations

from ..protocol import SERVO_COUNT, FastRead, FastWrite, ReadIn, Request, SetServo
from ..scheduler import FAST, Origin, Outgoing, write_frame
from ..state import ArmState, Control, ErrorKind, LinkState
from . import messages
from .base import UP, CoreBase
from .matching import is_write, servos_of


class Writes(CoreBase):
    """Write scheduling (mixed into ClientCore)."""

    def set_servo(self, servo: int, value: int, now: float, wall: float) -> bool:
        """Ask for servo 1-4 at `value`; False (and nothing sent) while disarmed."""
        SetServo(servo, value)  # raises ValueError on a bad servo or value
        if self.arm is not ArmState.ARMED:
            self._problem(wall, ErrorKind.REFUSED, messages.not_sent_disarmed(servo, value))
            return False
        self.commanded[servo - 1] = value
        key = FAST if self.fast_write and servo <= 3 else servo
        wanted = write_frame(key, self.commanded)
        if wanted is not None and wanted == self._in_flight_write(key):
            # The frame already on the wire carries exactly this: nothing newer to send.
            self.sched.unqueue_write(key)
        else:
            self.sched.queue_write(key)
        self._changed()
        return True

    def set_fast_write(self, on: bool) -> None:
        if on == self.fast_write:
            return
        self.fast_write = on
        queued = self.sched.writes
        if on and any(k in queued for k in (1, 2, 3)):
            for k in (1, 2, 3):
                self.sched.unqueue_write(k)
            self.sched.queue_write(FAST)
        elif not on and FAST in queued:
            self.sched.unqueue_write(FAST)
            for k in (1, 2, 3):
                self.sched.queue_write(k)
        self._changed()

    def set_polling(self, on: bool, now: float) -> None:
        if not on:
            # A poll queued but not yet sent is stale once polling is off; after a
            # failsafe on close it would be the last frame on the wire.
            self.sched.clear_polls()
        if on != self.polling:
            self.polling = on
            self._next_poll = now
            self._changed()

    def read_once(self) -> None:
        """One read-back now: 0x06 for servos 1-3 and 0x04 for servo 4."""
        if not self.sched.has_polls:
            self._queue_poll()

    def _queue_poll(self) -> None:
        frames: list[Request] = [FastRead(), ReadIn(SERVO_COUNT - 1)]
        self.sched.add_polls([Outgoing(Origin.POLL, f, f.encode()) for f in frames])

    def _schedule_poll(self, now: float) -> None:
        hz = self.config.poll_hz
        if not self.polling or hz <= 0 or now < self._next_poll:
            return
        if self.sched.has_polls or any(p.out.origin is Origin.POLL for p in self.in_flight):
            return  # the last poll is still out: polling never builds a backlog
        self._queue_poll()
        period = 1.0 / hz
        self._next_poll = (
            self._next_poll + period if self._next_poll + period > now else now + period
        )

    def _in_flight_write(self, key: int) -> Request | None:
        """The newest write for slot `key` on the wire, if any."""
        for p in reversed(self.in_flight):
            f = p.out.frame
            if key == FAST and isinstance(f, FastWrite):
                return f
            if key != FAST and isinstance(f, SetServo) and f.servo == key:
                return f
        return None

    def _next_frame(
        self, now: float, failsafe_only: bool = False, owed: bool = False
    ) -> Outgoing | None:
        """The next frame: only failsafe frames (`failsafe_only`), or while the failsafe
        is owed failsafe frames and reads, else by priority."""
        if failsafe_only:
            return self.sched.take_failsafe()
        armed = self.arm is ArmState.ARMED
        if owed:
            out = self.sched.take_failsafe_or_read()
        else:
            out = self.sched.next(self._build_write if armed else None)
        if out is None and armed and not owed:
            out = self._probe(now)
        if out is not None:
            sync = self.matcher.sync_for(out, now)
            if sync is not None:
                # Its reply could not be told from a late one: sync first (matching.py).
                self.sched.put_back(out)
                return sync
        return out

    def _build_write(self, key: int) -> Outgoing | None:
        frame = write_frame(key, self.commanded)
        if frame is None:
            return None
        return Outgoing(Origin.WRITE, frame, frame.encode())

    def _resend(self, out: Outgoing) -> None:
        """Queue `out` again if it went unconfirmed (never if refused) and is still the latest.

        Only while ARMED and control is not SAFETY PILOT (AUTO or UNKNOWN): the
        scheduler builds it from the commanded value at send time (latest value
        wins), one per timeout, until an echo, a change, a disarm, STOP or link loss.
        """
        if out.origin is not Origin.WRITE or self.arm is not ArmState.ARMED:
            return  # the failsafe's unpaid frames go again by the safety table's rules
        if self.control is Control.SAFETY_PILOT or self.link not in UP:
            return
        frame = out.frame
        if not is_write(frame):
            return
        values = [frame.value] if isinstance(frame, SetServo) else list(frame.values)
        for i, value in zip(servos_of(frame), values, strict=True):
            if self.commanded[i] != value:
                continue  # changed since: the newer value is queued or on the wire already
            key = FAST if self.fast_write and i < 3 else i + 1
            wanted = write_frame(key, self.commanded)
            if wanted is not None and wanted != self._in_flight_write(key):
                self.sched.queue_write(key)

    def submit(self, out: Outgoing) -> None:
        """An explicit request (bypasses arming); fails at once if the link is down."""
        if self.link is LinkState.DISCONNECTED:
            self._resolve(out, None, self._link_down_error(self.link_detail))
            return
        self.sched.add_explicit(out)
