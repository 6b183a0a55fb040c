"""Arming, STOP, failsafe batches and the owed failsafe; the link / arm transitions as a table.

Safety rules kept here:
- the failsafe an arm, STOP or close sends is reported when all four frames
  are answered: confirmed, refused by the safety pilot, or NOT confirmed (why);
- a link lost (or NO RESPONSE) while ARMED, or while a failsafe is unanswered,
  disarms and owes the failsafe: once the link is up again nothing but failsafe
  frames go out until all four are answered (to a silent board, one batch per
  OWED_RETRY), reported as "link back: failsafe sent, ...".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from ..errors import CorruptReply, EchoMismatch, FapError, LinkDown, RequestTimeout
from ..events import ArmChanged
from ..protocol import SERVO_COUNT, ErrorCode, ErrorReply, Reply, ServoEcho, SetServo
from ..scheduler import Origin, Outgoing
from ..state import ArmState, ErrorKind, LinkState
from . import messages
from .base import UP, CoreBase

OWED_RETRY = 1.0
"""Seconds between failsafe batches owed to a board that does not answer them."""

NO_RESPONSE_AFTER = 2
"""Timeouts in a row that make the link NO RESPONSE (one lost reply does not)."""


class Trigger(Enum):
    """What can change the arm state."""

    ARM = "arm"
    DISARM = "disarm"
    STOP = "stop"
    LINK_LOST = "link lost"
    NO_RESPONSE = "no response"


@dataclass(frozen=True)
class Step:
    arm: ArmState
    owes: bool
    """The board may hold a command the console no longer stands behind: failsafe first."""


_A, _D = ArmState.ARMED, ArmState.DISARMED

TRANSITIONS: dict[tuple[ArmState, Trigger], Step] = {
    # Arming sends the failsafe first: that batch is what would be owed.
    (_D, Trigger.ARM): Step(_A, owes=False),
    (_A, Trigger.ARM): Step(_A, owes=False),
    (_A, Trigger.DISARM): Step(_D, owes=False),
    (_D, Trigger.DISARM): Step(_D, owes=False),
    (_A, Trigger.STOP): Step(_D, owes=False),
    (_D, Trigger.STOP): Step(_D, owes=False),
    (_A, Trigger.LINK_LOST): Step(_D, owes=True),
    (_D, Trigger.LINK_LOST): Step(_D, owes=False),
    (_A, Trigger.NO_RESPONSE): Step(_D, owes=True),
    (_D, Trigger.NO_RESPONSE): Step(_D, owes=False),
}
"""(arm state, trigger) -> the next arm state and whether the failsafe is owed. An
unanswered failsafe owes it in every state (`failsafe_pending`)."""

ARM_NEEDS = frozenset({LinkState.CONNECTED})
"""Link states that allow arming (NO RESPONSE does not: a silent board cannot be armed for)."""


def step(arm: ArmState, trigger: Trigger) -> Step:
    return TRANSITIONS[(arm, trigger)]


@dataclass(eq=False)
class FailsafeBatch:
    """The four failsafe frames an arm, a STOP or a close sent, and how each was answered."""

    subject: str
    """How the outcome line starts: "STOP: failsafe", "failsafe sent to PORT before closing:"."""
    outcomes: dict[int, str] = field(default_factory=dict)
    """Servo index -> "ok", "refused" (0xFE) or why it was not confirmed."""
    unanswered: set[int] = field(default_factory=set)
    """Servos whose frame got no answer at all (timeout, link lost): it may not have arrived."""

    def line(self) -> str:
        """The outcome in one line, once every frame is answered (or given up)."""
        return messages.failsafe_line(self.subject, self.outcomes)


class Safety(CoreBase):
    """Arm, disarm, STOP and the failsafe (mixed into ClientCore)."""

    _failsafe_batch: FailsafeBatch | None = None
    _owed = False
    """The board may hold commands the console no longer stands behind: only failsafe
    frames go out until a batch of them is answered (module docstring)."""
    _owed_next = -math.inf
    _owed_told = False
    _owed_quiet = False
    """A silent owed batch was reported: the next ones to a silent board are not."""
    _owed_subject = messages.LINK_BACK

    def arm_now(self, now: float, wall: float) -> bool:
        """Arm from the failsafe values (sent first); False if the link is not up."""
        self._wall = wall
        if self.arm is ArmState.ARMED:
            return True
        if self.link not in ARM_NEEDS:
            self._problem(wall, ErrorKind.REFUSED, messages.cannot_arm(self.link))
            return False
        self.arm = step(self.arm, Trigger.ARM).arm
        self._owed = False  # arming sends the failsafe first: it is that batch
        self._emit(ArmChanged(wall, ArmState.ARMED, messages.ARMED))
        self._queue_failsafe(messages.ARMING_SUBJECT)
        self._changed()
        return True

    def disarm(self, now: float, wall: float, reason: str = messages.DISARMED_BY_USER) -> None:
        if self.arm is ArmState.DISARMED:
            return
        self.arm = step(self.arm, Trigger.DISARM).arm
        self.sched.drop_writes()
        self._adopt.clear()
        self._probe_wanted = False
        self._probe_read = None
        self._emit(ArmChanged(wall, ArmState.DISARMED, reason))
        self._changed()

    def stop(
        self,
        now: float,
        wall: float,
        reason: str = messages.STOP_REASON,
        subject: str = messages.STOP_SUBJECT,
        action: str = "STOP",
    ) -> None:
        """Failsafe values ahead of everything queued, then disarm.

        Queued explicit writes are cancelled too (they would move servos after
        the failsafe); queued reads stay. Once all four are answered, an
        ArmChanged says "`subject` confirmed by the board" or why not. `action`
        names it when the link is down and nothing is sent.
        """
        self._wall = wall
        if self.link in UP or self.boot.waiting:  # the port is open: never held back
            self._queue_failsafe(subject)
            for out in self.sched.take_explicit_writes():
                self._resolve(out, None, FapError("cancelled by STOP"))
        else:
            reason = messages.no_failsafe_sent(action, self.link)
        self.disarm(now, wall, reason)
        self._changed()

    def cancel_queued_writes(self, error: FapError) -> int:
        """End the explicit writes not yet on the wire with `error` (never sent); how many."""
        taken = self.sched.take_explicit_writes()
        for out in taken:
            self._resolve(out, None, error)
        if taken:
            self._changed()
        return len(taken)

    def fail_all(
        self, error: FapError, why: str = messages.LOST_BEFORE, wall: float | None = None
    ) -> None:
        """End every queued and in-flight request with `error` (closing, link lost).

        `why` is what a failsafe outcome says about frames this ends ("{}": their servos).
        """
        self._fail_why = why
        if wall is not None:
            self._wall = wall
        for p in self.in_flight:
            self._report_garbage(p)
        pending = [p.out for p in self.in_flight]
        self.in_flight.clear()
        pending += self.sched.take_all()
        self._unsent.clear()
        for out in pending:
            self._resolve(out, None, error)

    @property
    def failsafe_pending(self) -> bool:
        """Failsafe frames still queued or unanswered."""
        return self.sched.has_failsafe or any(
            p.out.origin is Origin.FAILSAFE for p in self.in_flight
        )

    def _owe(self, owe: bool, now: float = -math.inf, subject: str = messages.LINK_BACK) -> None:
        if owe and not self._owed:
            self._owed, self._owed_next, self._owed_told = True, now, False
            self._owed_subject = subject

    def _owed_due(self, now: float) -> bool:
        return (
            self._owed and not self.closing and not self.failsafe_pending and now >= self._owed_next
        )

    def _send_owed(self, now: float, wall: float) -> None:
        """The owed failsafe batch: at once on a link that answers, else every OWED_RETRY."""
        self._owed_next = now + (OWED_RETRY if self.link is LinkState.NO_RESPONSE else 0.0)
        if not self._owed_told:
            self._owed_told = True
            self._emit(ArmChanged(wall, self.arm, messages.OWED))
        self._queue_failsafe(self._owed_subject)

    def _queue_failsafe(self, subject: str) -> None:
        # A newer batch replaces an unfinished one: only the newest reports.
        batch = self._failsafe_batch = FailsafeBatch(subject)
        self.failsafe_outcome = None
        frames: list[Outgoing] = []
        for i, value in enumerate(self.config.failsafe):
            self.commanded[i] = value
            frame = SetServo(i + 1, value)

            def done(reply: Reply | None, error: BaseException | None, i: int = i) -> None:
                self._failsafe_answered(batch, i, reply, error)

            frames.append(Outgoing(Origin.FAILSAFE, frame, frame.encode(), done))
        self.sched.replace_failsafe(frames)

    def _failsafe_answered(
        self, batch: FailsafeBatch, i: int, reply: Reply | None, error: BaseException | None
    ) -> None:
        if batch is not self._failsafe_batch:
            return
        if error is None and isinstance(reply, ServoEcho):
            outcome = "ok"
        elif isinstance(reply, ErrorReply):
            outcome = "refused" if reply.kind is ErrorCode.SAFETY_PILOT else reply.label
        elif isinstance(error, EchoMismatch):
            outcome = "a wrong echo"
        elif isinstance(error, CorruptReply):
            outcome = "a corrupted reply"
        elif isinstance(error, LinkDown):
            outcome = self._fail_why
        else:
            outcome = "no answer"
        batch.outcomes[i] = outcome
        if isinstance(error, LinkDown) or (
            isinstance(error, RequestTimeout) and not isinstance(error, CorruptReply)
        ):
            batch.unanswered.add(i)
        if len(batch.outcomes) == SERVO_COUNT:
            self._failsafe_batch = None
            self.failsafe_outcome = batch.line()
            silent = len(batch.unanswered) == SERVO_COUNT
            if not batch.unanswered:
                self._owed = False  # every frame answered: the board holds no old command
            elif self.arm is ArmState.DISARMED:
                self._owe(True, self._owed_next, messages.AGAIN)
            owed_batch = self._owed and batch.subject == self._owed_subject
            if not (silent and owed_batch and self._owed_quiet):
                self._emit(ArmChanged(self._wall, self.arm, self.failsafe_outcome))
            self._owed_quiet = silent and owed_batch
            self._changed()
