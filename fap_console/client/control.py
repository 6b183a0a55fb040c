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
"""

from __future__ import annotations

from ..events import ControlChanged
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
from ..scheduler import Origin, Outgoing
from ..state import ArmState, Control, ControlChange, ErrorKind
from . import messages
from .base import CoreBase
from .matching import is_write, servos_of

PROBE_READ_FRESH = 0.05
"""Seconds a probe's own read-back stays good enough to re-send as the probe."""

CONTROL_FRESH = 2.0
"""Seconds without evidence after which the control word is shown as last seen, not
as now (at least 2.5 probe periods: armed, probes bring evidence in time)."""

_ERROR_KINDS: dict[ErrorCode | None, ErrorKind] = {
    ErrorCode.GENERAL: ErrorKind.GENERAL,
    ErrorCode.SAFETY_PILOT: ErrorKind.SAFETY_PILOT,
    ErrorCode.CHECKSUM: ErrorKind.CHECKSUM,
}


class ControlRules(CoreBase):
    """Control inference (mixed into ClientCore)."""

    def _set_control(self, now: float, wall: float, new: Control) -> None:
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
            self.sched.drop_writes()  # refused now, and never replayed later
        elif known is Control.SAFETY_PILOT and new is Control.AUTOPILOT:
            # Control came back: adopt what the board reports.
            self.sched.drop_writes()
            self._adopt = set(range(SERVO_COUNT))
            self.read_once()
        self._changed()

    def _echoed(self, req: SetServo | FastWrite, now: float, wall: float) -> None:
        """The board echoed `req`: it holds those values, and the autopilot has control."""
        servos = [req.servo - 1] if isinstance(req, SetServo) else [0, 1, 2]
        values = [req.value] if isinstance(req, SetServo) else list(req.values)
        for i, v in zip(servos, values, strict=True):
            self.acknowledged[i] = v
            self._expected[i] = v
            self._adopt.discard(i)
        self._set_control(now, wall, Control.AUTOPILOT)

    def _unconfirmed(self, out: Outgoing) -> None:
        """A write of `out` may or may not have taken effect: its servos' values are unknown."""
        if is_write(out.frame) and out.origin is not Origin.PROBE:
            for i in servos_of(out.frame):
                self._expected[i] = None

    def _board_error(self, out: Outgoing, reply: Reply, now: float, wall: float) -> None:
        assert isinstance(reply, ErrorReply)
        kind = _ERROR_KINDS.get(reply.kind, ErrorKind.UNKNOWN_CODE)
        asked = messages.what(out.frame, out.data)
        expected = reply.kind in out.expect
        if reply.kind is not ErrorCode.SAFETY_PILOT:
            self._problem(wall, kind, messages.board_error(reply.label, asked), expected)
            return
        if out.origin in (Origin.PROBE, Origin.FAILSAFE) and self.control is Control.SAFETY_PILOT:
            # The expected answer: it confirms the mode (an owed failsafe goes again at
            # the probe rate: a probe too). Counted apart, so the user's own refused
            # commands stand out in the log and the count; the failsafe's round line
            # says how it went.
            self.probe_refusals += 1
        else:
            whose = {Origin.PROBE: "probe ", Origin.FAILSAFE: "failsafe "}.get(out.origin, "")
            self._problem(wall, kind, messages.refused(whose, asked), expected)
        self._set_control(now, wall, Control.SAFETY_PILOT)

    def _read_back(self, i: int, value: int, now: float, wall: float) -> None:
        self.readback[i] = value
        self._readback_at[i] = now
        self.readback_stale = False
        owed = any(j == i for j, _ in self.safety.unpaid)
        if i in self._adopt and self.control is Control.AUTOPILOT:
            if owed:
                return  # its failsafe is still to come: that, not this, is what it will hold
            self._adopt.discard(i)
            self.commanded[i] = value
            self._expected[i] = value
        elif self._expected[i] is not None and value != self._expected[i]:
            # In AUTO a read-back is what the board holds: one that left it is the
            # safety pilot's stick. (Armed, a probe confirms it soon.)
            self._probe_wanted = self.arm is ArmState.ARMED
            self._set_control(now, wall, Control.SAFETY_PILOT)

    def _check_staleness(self, now: float) -> None:
        """Mark the control word old news once no answer has shown it for CONTROL_FRESH."""
        fresh = max(CONTROL_FRESH, 2.5 * self.safety.probe_period)
        stale = self.control is not Control.UNKNOWN and now - self._last_evidence > fresh
        if stale != self._control_stale:
            self._control_stale = stale
            self._changed()

    def _probe(self, now: float) -> Outgoing | None:
        """A write of a value the board already holds, at most probe_hz, to learn who has control.

        An echo means AUTO, 0xFE SAFETY PILOT; either way nothing moves. The value
        is the servo's acknowledged one (`_expected`), else its read-back, read
        again just before (in AUTO a read-back is the autopilot's last command; in
        MANUAL the write is refused). A servo with neither, or with a write of its
        own on the wire, is never probed.
        """
        hz = self.config.probe_hz
        if hz <= 0:
            return None
        busy = {i for p in self.in_flight if is_write(p.out.frame) for i in servos_of(p.out.frame)}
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
