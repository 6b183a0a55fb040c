"""Who has the aircraft: probes, adopting read-backs on a hand-back, the values the board holds.

Rules kept here:
- evidence of who has control: an echo (AUTO), a 0xFE (MANUAL), and a read-back
  that left a value the board holds (MANUAL: in AUTO a read-back is the autopilot's
  last command); armed or not, with or without a debt;
- with no evidence for CONTROL_FRESH the word is old news: the snapshot says when
  it was last seen (`control_seen`) instead of stating it;
- a mode probe re-sends only a value the board holds (acknowledged, else a
  read-back read just before), so in AUTO it moves nothing and in MANUAL it is
  refused; a write that went unconfirmed makes its servo's value unknown;
- control coming back from the safety pilot adopts what the board reports
  instead of replaying anything, so board and screen agree and nothing moves
  (a servo whose failsafe is still owed adopts nothing: the failsafe comes first);
- a silent board (NO RESPONSE) or a lost link leaves control UNKNOWN.

`ControlRules` is a part the core owns: it holds the control word, its timeline,
the values the board holds (acknowledged, read back, expected) and the probes'
state. The core tells it what the board answered (`echoed`, `board_error`,
`read_back`, `unconfirmed`) and what happened to the link and the arming
(`silent`, `link_lost`, `disarmed`); the scheduler's writes and the commanded
values it changes through their own methods.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable

from ..events import ClientEvent, ControlChanged
from ..protocol import (
    SERVO_COUNT,
    ErrorCode,
    ErrorReply,
    FastWrite,
    ReadIn,
    ReadInReply,
    Reply,
    SetServo,
)
from ..state import Control, ControlChange, ErrorKind
from . import messages
from .matching import Matcher, is_write, servos_of
from .safety import SafetyTable
from .scheduler import Origin, Outgoing, Scheduler
from .writes import Writes

PROBE_READ_FRESH = 0.05
"""Seconds a probe's own read-back stays good enough to re-send as the probe."""

CONTROL_FRESH = 2.0
"""Seconds without evidence after which the control word is shown as last seen, not
as now (at least 2.5 probe periods: armed, probes bring evidence in time)."""

READBACK_OLD_POLLS = 3
"""Polls in a row a servo's read may fail, the others answered, before its value is old."""
READBACK_OLD_MIN = 1.0
"""Seconds at least (a fast poll rate or a read's retry must not flicker the mark)."""
TIMELINE = 8
"""Control changes kept in `Snapshot.control_timeline`."""

_ERROR_KINDS: dict[ErrorCode | None, ErrorKind] = {
    ErrorCode.GENERAL: ErrorKind.GENERAL,
    ErrorCode.SAFETY_PILOT: ErrorKind.SAFETY_PILOT,
    ErrorCode.CHECKSUM: ErrorKind.CHECKSUM,
}

Problem = Callable[[float, ErrorKind, str, bool], None]
"""Counts and logs a problem (wall time, kind, message, expected): the core's."""


def refusal_counted_apart(origin: Origin, control: Control) -> bool:
    """Whether a 0xFE to a frame sent as `origin`, with the console's word for who has
    control `control` as it came, is the expected answer, counted apart (the log's
    `probes refused (0xFE)`) rather than a problem.

    A mode probe's always: it asks who has control, so its 0xFE is the answer even as
    the first news of a takeover (a loaded machine's probe can go before the poll whose
    read-back would have told it). A failsafe frame's once the console says SAFETY PILOT
    (an owed failsafe goes again at the probe rate: a probe too); its first refusal, the
    news, is a problem, and its round's line says how it went. The user's own refused
    commands always stand out, in the log and the count."""
    return origin is Origin.PROBE or (origin is Origin.FAILSAFE and control is Control.SAFETY_PILOT)


class ControlRules:
    """Who has control, and what the board holds (see the module docstring)."""

    def __init__(
        self,
        probe_hz: float,
        safety: SafetyTable,
        sched: Scheduler,
        matcher: Matcher,
        writes: Writes,
        emit: Callable[[ClientEvent], None],
        problem: Problem,
        changed: Callable[[], None],
    ) -> None:
        self._probe_hz = probe_hz
        self._safety = safety
        self._sched = sched
        self._matcher = matcher
        self._writes = writes
        self._emit = emit
        self._problem = problem
        self._changed = changed
        self.control = Control.UNKNOWN
        self._known_control = Control.UNKNOWN
        """The last control other than UNKNOWN (a hand-back can go through UNKNOWN)."""
        self.timeline: deque[ControlChange] = deque(maxlen=TIMELINE)
        self.acknowledged: list[int | None] = [None] * SERVO_COUNT
        self.readback: list[int | None] = [None] * SERVO_COUNT
        self.readback_stale = False
        """The read-backs are from before the board stopped answering or the link went down."""
        # What the board holds as the autopilot's command: the last echo, or the
        # value adopted on return to AUTO; None once a write to it went unconfirmed
        # (it may or may not have taken effect). Probes re-send it, so they never
        # move a servo.
        self._expected: list[int | None] = [None] * SERVO_COUNT
        self._readback_at: list[float] = [-math.inf] * SERVO_COUNT
        self._probe_read: tuple[int, float] | None = None
        """(servo index, when sent) of a probe's read, whose answer the probe re-sends."""
        self.probe_refusals = 0
        self._last_probe = -math.inf
        self._last_evidence = -math.inf
        self._evidence_wall = 0.0
        """The wall time of the last evidence of who has control."""
        self._control_stale = False
        """No evidence for CONTROL_FRESH: `control` is old news."""
        self._probe_wanted = False
        self._adopt: set[int] = set()

    # -- what the core reads ---------------------------------------------------------------
    @property
    def readback_at(self) -> tuple[float, ...]:
        """When each servo's read-back was last read (monotonic seconds)."""
        return tuple(self._readback_at)

    def old_readbacks(self, poll_hz: float) -> tuple[bool, ...]:
        """Per servo: is its read-back old news, not read for `READBACK_OLD_POLLS` poll
        periods (at least `READBACK_OLD_MIN` s) before the newest read of any servo? A
        pane of values the board sends in turn showed one that stopped coming (every
        one of its replies damaged on a noisy line) as fresh for as long as it lasted."""
        newest = max(self._readback_at)
        period = READBACK_OLD_POLLS / poll_hz if poll_hz > 0 else 0.0
        after = max(READBACK_OLD_MIN, period)
        return tuple(
            value is not None and newest - at > after
            for value, at in zip(self.readback, self._readback_at, strict=True)
        )

    @property
    def control_seen(self) -> float | None:
        """The wall time control was last shown, once that is old news (else None)."""
        return self._evidence_wall if self._control_stale else None

    def held(self, i: int) -> int | None:
        """The value the board is known to hold for servo index `i` (None: not known)."""
        return self._expected[i]

    # -- what happened to the link and the arming ------------------------------------------
    def stale_readbacks(self) -> None:
        """The board stopped answering or the link went down: the read-backs are old."""
        self.readback_stale = True

    def disarmed(self) -> None:
        """No longer armed: no adopting, no probe wanted or under way."""
        self._adopt.clear()
        self._probe_wanted = False
        self._probe_read = None

    def link_lost(self, now: float, wall: float) -> None:
        """The board may have been reset behind the lost link: nothing is known of it."""
        self._adopt.clear()
        self._probe_wanted = False
        self._expected = [None] * SERVO_COUNT
        self.set_control(now, wall, Control.UNKNOWN)
        self._known_control = Control.UNKNOWN  # a new link starts with no knowledge

    def set_control(self, now: float, wall: float, new: Control) -> None:
        if new is not Control.UNKNOWN:
            self._last_evidence, self._evidence_wall = now, wall
            if self._control_stale:
                self._control_stale = False
                self._changed()
        elif self._control_stale:
            self._control_stale = False  # UNKNOWN says it all: nothing is "last seen"
            self._changed()
        old = self.control
        if new is old:
            return
        known = self._known_control
        if new is not Control.UNKNOWN:
            self._known_control = new
        self.control = new
        self.timeline.append(ControlChange(wall, new))
        self._emit(ControlChanged(wall, old, new))
        if new is Control.SAFETY_PILOT:
            self._sched.drop_writes()  # refused now, and never replayed later
        elif known is Control.SAFETY_PILOT and new is Control.AUTOPILOT:
            # Control came back: adopt what the board reports.
            self._sched.drop_writes()
            self._adopt = set(range(SERVO_COUNT))
            self._writes.read_once()
        self._changed()

    # -- what the board answered ---------------------------------------------------------
    def echoed(self, req: SetServo | FastWrite, now: float, wall: float) -> None:
        """The board echoed `req`: it holds those values, and the autopilot has control."""
        servos = [req.servo - 1] if isinstance(req, SetServo) else [0, 1, 2]
        values = [req.value] if isinstance(req, SetServo) else list(req.values)
        for i, v in zip(servos, values, strict=True):
            self.acknowledged[i] = v
            self._expected[i] = v
            self._adopt.discard(i)
        self.set_control(now, wall, Control.AUTOPILOT)

    def unconfirmed(self, out: Outgoing) -> None:
        """A write of `out` may or may not have taken effect: its servos' values are unknown."""
        if is_write(out.frame) and out.origin is not Origin.PROBE:
            for i in servos_of(out.frame):
                self._expected[i] = None

    def board_error(self, out: Outgoing, reply: ErrorReply, now: float, wall: float) -> None:
        kind = _ERROR_KINDS.get(reply.kind, ErrorKind.UNKNOWN_CODE)
        asked = messages.what(out.frame, out.data)
        expected = reply.kind in out.expect
        if reply.kind is not ErrorCode.SAFETY_PILOT:
            self._problem(wall, kind, messages.board_error(reply.label, asked), expected)
            return
        if refusal_counted_apart(out.origin, self.control):
            self.probe_refusals += 1
        else:
            whose = "failsafe " if out.origin is Origin.FAILSAFE else ""
            self._problem(wall, kind, messages.refused(whose, asked), expected)
        self.set_control(now, wall, Control.SAFETY_PILOT)

    def read_back(self, i: int, value: int, now: float, wall: float) -> None:
        self.readback[i] = value
        self._readback_at[i] = now
        self.readback_stale = False
        owed = any(j == i for j, _ in self._safety.unpaid)
        if i in self._adopt and self.control is Control.AUTOPILOT:
            if owed:
                return  # its failsafe is still to come: that, not this, is what it will hold
            self._adopt.discard(i)
            self._writes.adopt(i, value)
            self._expected[i] = value
        elif self._expected[i] is not None and value != self._expected[i]:
            # In AUTO a read-back is what the board holds: one that left it is the
            # safety pilot's stick. (Armed, a probe confirms it soon.)
            self._probe_wanted = self._safety.armed
            self.set_control(now, wall, Control.SAFETY_PILOT)

    def check_staleness(self, now: float) -> None:
        """Mark the control word old news once no answer has shown it for CONTROL_FRESH."""
        fresh = max(CONTROL_FRESH, 2.5 * self._safety.probe_period)
        stale = self.control is not Control.UNKNOWN and now - self._last_evidence > fresh
        if stale != self._control_stale:
            self._control_stale = stale
            self._changed()

    # -- probes -------------------------------------------------------------------------------
    def probe_due(self) -> float:
        """The earliest time `probe` may send one (it may find nothing to send then);
        inf with probes off. A bound for the link thread's sleep, never a promise."""
        hz = self._probe_hz
        if hz <= 0:
            return math.inf
        spacing = 1.0 / hz
        due = self._last_probe + spacing
        if not self._probe_wanted:
            due = max(due, self._last_evidence + spacing)
        return due

    def probe(self, now: float) -> Outgoing | None:
        """A write of a value the board already holds, at most probe_hz, to learn who has control.

        An echo means AUTO, 0xFE SAFETY PILOT; either way nothing moves. The value
        is the servo's acknowledged one (`_expected`), else its read-back, read
        again just before (in AUTO a read-back is the autopilot's last command; in
        MANUAL the write is refused). A servo with neither, or with a write of its
        own on the wire, is never probed.
        """
        hz = self._probe_hz
        if hz <= 0:
            return None
        busy = {
            i
            for p in self._matcher.in_flight
            if is_write(p.out.frame)
            for i in servos_of(p.out.frame)
        }
        if self._probe_read is not None:
            i, sent = self._probe_read
            if self._readback_at[i] < sent:
                return None  # its answer is still to come
            self._probe_read = None
            value = self.readback[i]
            if (
                now - self._readback_at[i] <= PROBE_READ_FRESH
                and value is not None
                and i not in busy
            ):
                return _probe_write(i, value)
        spacing = 1.0 / hz
        if now - self._last_probe < spacing:
            return None
        if not self._probe_wanted and now - self._last_evidence < spacing:
            return None  # an echo or a refusal told us recently
        for i in range(SERVO_COUNT):
            held = self._expected[i]
            if held is not None and i not in busy:
                self._last_probe = now
                self._probe_wanted = False
                return _probe_write(i, held)
        for i in range(SERVO_COUNT):
            if self.readback[i] is not None and i not in busy:
                self._last_probe = now
                self._probe_wanted = False
                self._probe_read = (i, now)
                frame = ReadIn(i)

                def done(reply: Reply | None, error: BaseException | None) -> None:
                    if not isinstance(reply, ReadInReply):
                        self._probe_read = None  # no fresh value: no probe this time

                return Outgoing(Origin.PROBE, frame, frame.encode(), done)
        return None


def _probe_write(i: int, value: int) -> Outgoing:
    frame = SetServo(i + 1, value)
    return Outgoing(Origin.PROBE, frame, frame.encode())
