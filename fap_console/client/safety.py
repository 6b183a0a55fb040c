"""The failsafe's one table: the arm state, the debt per servo, and what pays it.

Modelled on h11's `_state.py`: everything that changes the arm state or the
failsafe debt goes through `SafetyTable`; `TABLE` *is* the rule (a pair it does
not name is a bug, and raises); the table answers with values (frames to send,
round reports), never callbacks, and the core acts on them. It is pure: no
clock of its own, no port, no events; time is an argument.

The rules (docs/safety.md states each with its test):
- a STOP, a disarm, a close while armed, arming, and a link lost or silent while
  armed each start a new debt (an *epoch*): every servo's failsafe frame owed;
- a servo's debt is paid only by the board's echo of that servo with its failsafe
  value, to a frame of the current epoch. Every other outcome (`Refused` 0xFE,
  `Corrupted`: 0xFD, 0xFF, a wrong echo, a corrupted reply; `Unanswered`: no
  reply, the link lost mid-batch; `NotSent`) leaves it owed;
- the unpaid frames go again, as one round: to a board that answered badly or
  lost a reply within RETRY_SOON, after a refusal at the probe rate (harmless:
  in MANUAL they are refused, in AUTO they are the failsafe, so the first servo
  command the board accepts after a hand-back is the failsafe), to a silent board
  once every OWED_RETRY;
- while anything is owed only failsafe frames go out (the core holds everything
  else), armed or not;
- a round a person asked for (STOP, disarm, close, arming) is *urgent*: it goes at
  once, past the boot wait and the quiet guard; the rest wait for both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum, auto

from ..events import Subject
from ..state import (
    ArmState,
    Corrupted,
    Echoed,
    Garble,
    LinkState,
    NotSent,
    Outcome,
    Refused,
    Silence,
    Unanswered,
)

__all__ = [
    "TABLE",
    "Corrupted",
    "Debt",
    "Echoed",
    "Event",
    "FailsafeFrame",
    "Garble",
    "NotSent",
    "Outcome",
    "Refused",
    "Report",
    "SafetyTable",
    "Silence",
    "Step",
    "Subject",
    "Unanswered",
]

OWED_RETRY = 1.0
"""Seconds between rounds owed to a board that does not answer them."""

RETRY_SOON = 0.1
"""Seconds before the unpaid frames go again to a board that answered them badly
(0xFD, 0xFF, a wrong echo, a corrupted reply) or lost one reply: well within 250 ms."""

NO_RESPONSE_AFTER = 2
"""Timeouts in a row that make the link NO RESPONSE (one lost reply does not)."""

ARM_NEEDS = frozenset({LinkState.CONNECTED})
"""Link states that allow arming (NO RESPONSE does not: a silent board cannot be armed for)."""


# -- events and the table -------------------------------------------------------------


class Event(Enum):
    """What can change the arm state or start a debt."""

    ARM = auto()
    DISARM = auto()
    STOP = auto()
    CLOSE = auto()
    LINK_LOST = auto()
    SILENT = auto()
    """The board stopped answering (NO RESPONSE)."""


class Debt(Enum):
    """What an event does to the failsafe debt."""

    KEEP = auto()
    """Unchanged: what is owed stays owed, nothing new."""
    OWE = auto()
    """A new epoch: every servo's failsafe frame owed, none sent yet."""


@dataclass(frozen=True)
class Step:
    """One row of `TABLE`: the next arm state and what happens to the debt."""

    arm: ArmState
    debt: Debt
    subject: Subject | None = None
    """The next round's subject, when anything is owed (None: as it was)."""
    urgent: bool = False
    """The next round goes at once: a person asked for it."""


_A, _D = ArmState.ARMED, ArmState.DISARMED
_E = Event

TABLE: dict[tuple[ArmState, Event], Step] = {
    # Arming sends the failsafe first: a known starting point, and writes wait for its echo.
    (_D, _E.ARM): Step(_A, Debt.OWE, Subject.ARMING, urgent=True),
    # Disarming leaves no command standing: the board goes to the failsafe.
    (_A, _E.DISARM): Step(_D, Debt.OWE, Subject.DISARM, urgent=True),
    (_A, _E.STOP): Step(_D, Debt.OWE, Subject.STOP, urgent=True),
    (_D, _E.STOP): Step(_D, Debt.OWE, Subject.STOP, urgent=True),
    (_A, _E.CLOSE): Step(_D, Debt.OWE, Subject.CLOSING, urgent=True),
    # Closing disarmed sends what is still owed, now.
    (_D, _E.CLOSE): Step(_D, Debt.KEEP, Subject.CLOSING, urgent=True),
    # The board may hold a command the console no longer stands behind.
    (_A, _E.LINK_LOST): Step(_D, Debt.OWE, Subject.LINK_BACK),
    (_D, _E.LINK_LOST): Step(_D, Debt.KEEP, Subject.LINK_BACK),
    (_A, _E.SILENT): Step(_D, Debt.OWE, Subject.AGAIN),
    (_D, _E.SILENT): Step(_D, Debt.KEEP),
}
"""(arm state, event) -> the next arm state and what happens to the debt. A pair not
named is no transition (arming while armed, disarming while disarmed: the core asks
`armed` first); `SafetyTable.handle` raises on one, as h11 raises on an event its
table does not allow."""


@dataclass(frozen=True)
class FailsafeFrame:
    """One failsafe frame the table handed out: servo index, value, and its epoch."""

    servo: int
    value: int
    epoch: int


@dataclass(frozen=True)
class Report:
    """A round's outcome, once every frame of it has one."""

    subject: Subject
    outcomes: tuple[tuple[int, Outcome], ...]
    """(servo index, outcome) for the round's frames, by servo."""
    paid: bool
    """Nothing is owed any more: every servo echoed, in this round or before."""
    repeat: bool
    """Not its epoch's first, and the same outcomes as the round before (a silent board,
    a pilot holding on): the core does not say it again."""
    first: bool
    """The first round of its epoch."""

    @property
    def confirmed(self) -> bool:
        """The board echoed every frame of the round."""
        return all(isinstance(o, Echoed) for _, o in self.outcomes)

    @property
    def refused(self) -> tuple[int, ...]:
        """The servo indexes whose frame the safety pilot refused (0xFE)."""
        return tuple(i for i, o in self.outcomes if isinstance(o, Refused))


@dataclass
class _Round:
    subject: Subject
    urgent: bool
    servos: tuple[int, ...]
    outcomes: dict[int, Outcome] = field(default_factory=dict)


@dataclass(frozen=True)
class ReadMark:
    """When values were read from the board, for a probe that re-sends them: the epoch,
    and whether its failsafe was still owed (the board may not have held it yet)."""

    epoch: int
    owed: bool


NEVER_READ = ReadMark(-1, owed=True)
"""The mark of values never read: no probe re-sends them."""


class SafetyTable:
    """The arm state and the failsafe debt; see the module docstring."""

    def __init__(self, failsafe: tuple[int, ...], probe_hz: float) -> None:
        self.failsafe = failsafe
        self.probe_period = 1.0 / probe_hz if probe_hz > 0 else OWED_RETRY
        self.arm = ArmState.DISARMED
        self.epoch = 0
        self._debt: list[Outcome | None] = [None] * len(failsafe)
        """Per servo: None (nothing owed) or its latest outcome in this epoch."""
        self._subject = Subject.AGAIN
        self._urgent = False
        self._first = False
        """The next round is its epoch's first."""
        self._round: _Round | None = None
        """The round handed out and not yet answered in full."""
        self._last: _Round | None = None
        self._last_done = -math.inf
        self._announced = False
        self.announce = False
        """The round `take_round` just handed out is its epoch's first one nobody asked
        for (the owed failsafe): the core says why it goes first."""

    # -- questions the core asks ------------------------------------------------------
    def mark(self) -> ReadMark:
        """The mark to take just before reading values a probe may re-send."""
        return ReadMark(self.epoch, self.owed)

    def still_held(self, mark: ReadMark) -> bool:
        """Are values read at `mark` still what the board holds, as far as the failsafe goes?
        Not if a failsafe was owed since (a STOP, a lost link), nor if one was owed while
        they were read: they may be the values the failsafe then replaced (the stateful
        search: a STOP's frame damaged, the board read before its re-send landed, then the
        probe drove servo 1 off its failsafe)."""
        return not mark.owed and mark.epoch == self.epoch

    @staticmethod
    def can_arm(link: LinkState) -> bool:
        return link in ARM_NEEDS

    @property
    def armed(self) -> bool:
        return self.arm is ArmState.ARMED

    @property
    def owed(self) -> bool:
        """Anything owed: only failsafe frames may go out."""
        return any(o is not None and not isinstance(o, Echoed) for o in self._debt)

    @property
    def unpaid(self) -> tuple[tuple[int, Outcome], ...]:
        """(servo index, latest outcome) of each servo still owed."""
        return tuple(
            (i, o) for i, o in enumerate(self._debt) if o is not None and not isinstance(o, Echoed)
        )

    @property
    def sending(self) -> bool:
        """A round is out (handed out, not answered in full)."""
        return self._round is not None

    @property
    def urgent(self) -> bool:
        """The round out, or the next one, goes past the boot wait and the quiet guard."""
        return self._round.urgent if self._round is not None else self._urgent

    def due(self, now: float, silent: bool) -> bool:
        """Is a round of the unpaid frames due at `now` (`silent`: the board does not answer)?
        An epoch's first round always is (all four frames, paid or not)."""
        if self._round is not None:
            return False
        if self._first:
            return True
        if not self.owed:
            return False
        if self._urgent or self._last is None:
            return True
        return now >= self._last_done + self._retry_after(silent)

    def settled(self, silent: bool) -> bool:
        """Nothing more to wait for on closing: the round out is answered, and nothing is
        owed or a new round would not be soon (refused by the pilot, a silent board)."""
        if self._round is not None or self._first:
            return False
        if not self.owed:
            return True
        if self._urgent:
            return False
        return self._retry_after(silent) > RETRY_SOON

    # -- events -----------------------------------------------------------------------
    def handle(
        self, event: Event, *, port_open: bool = True, held: frozenset[int] = frozenset()
    ) -> Step:
        """Apply `event`; the table's row for it. A pair the table does not name raises.

        `held`: servos the board is known to hold at their failsafe value (echoed since
        the link came up, nothing sent to them since): a new debt starts paid for them,
        though its first round still sends all four (a person asked for the failsafe)."""
        try:
            row = TABLE[(self.arm, event)]
        except KeyError:
            raise ValueError(f"{event.name} is no transition while {self.arm}") from None
        self.arm = row.arm
        if row.debt is Debt.OWE:
            self.epoch += 1
            self._debt = [Echoed() if i in held else NotSent() for i in range(len(self.failsafe))]
            self._round = None  # a newer round replaces an unfinished one: only it reports
            self._first = True
            self._subject = row.subject or Subject.AGAIN
            self._urgent = row.urgent
            self._announced = False
        elif self.owed and row.subject is not None:
            self._subject, self._urgent = row.subject, row.urgent
        if not port_open and self.owed:
            # Nothing can go now: it is the failsafe owed on the next link, which waits
            # for the board to answer there.
            self._subject, self._urgent = Subject.LINK_BACK, False
        if event is Event.LINK_LOST:
            self._last = None  # the next link starts its rounds afresh
        return row

    def take_round(self) -> list[FailsafeFrame]:
        """The round's frames (the caller checked `due`): all four in an epoch's first
        round, else the unpaid ones."""
        if self._first:
            servos = tuple(range(len(self.failsafe)))
        else:
            servos = tuple(i for i, _ in self.unpaid)
        self._round = _Round(self._subject, self._urgent, servos)
        self.announce = not self._urgent and not self._announced
        self._announced = self._announced or self.announce
        self._urgent = False
        return [FailsafeFrame(i, self.failsafe[i], self.epoch) for i in servos]

    def answered(self, frame: FailsafeFrame, outcome: Outcome, now: float) -> Report | None:
        """`frame` got `outcome`; the round's report once every frame of it has one."""
        if frame.epoch != self.epoch:
            return None  # an older debt's frame: this epoch is paid by its own
        # The latest outcome stands: a frame after an echo may have been damaged into
        # another value on the way (the fixed checksum cannot tell), so only its own
        # echo pays again. But 0xFE and 0xFD say the board applied nothing: a servo
        # paid stays paid.
        kept = isinstance(outcome, Refused) or outcome == Corrupted(Garble.CHECKSUM)
        if not (kept and isinstance(self._debt[frame.servo], Echoed)):
            self._debt[frame.servo] = outcome
        rnd = self._round
        if rnd is None or frame.servo not in rnd.servos or frame.servo in rnd.outcomes:
            return None  # a late echo of an earlier round: it pays, the round reports
        rnd.outcomes[frame.servo] = outcome
        if len(rnd.outcomes) < len(rnd.servos):
            return None
        self._round = None
        last, self._last, self._last_done = self._last, rnd, now
        first, self._first = self._first, False
        self._subject = Subject.AGAIN
        outcomes = tuple(sorted(rnd.outcomes.items()))
        repeat = (
            not first
            and last is not None
            and sorted(last.outcomes.items()) == list(outcomes)
            and self.owed
        )
        return Report(rnd.subject, outcomes, not self.owed, repeat, first)

    def paid_late(self, frame: FailsafeFrame) -> Report | None:
        """A late echo of `frame` (it came after its timeout): it pays too. A report if
        that paid the whole debt while no round is out (none would say it)."""
        if frame.epoch != self.epoch or not self.owed:
            return None
        self._debt[frame.servo] = Echoed()
        if self.owed or self._round is not None:
            return None
        subject = self._last.subject if self._last is not None else self._subject
        return Report(subject, ((frame.servo, Echoed()),), True, False, False)

    # -- internals --------------------------------------------------------------------
    def _retry_after(self, silent: bool) -> float:
        if silent:
            return OWED_RETRY
        if all(isinstance(o, Refused) for _, o in self.unpaid):
            return self.probe_period
        return RETRY_SOON
