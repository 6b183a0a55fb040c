"""A stateful search for holes in the failsafe (issue 15, item 8): `FailsafeSearch`.

`Line` is a ClientCore and the emulator's board model (9600 baud, its own sticks)
on one virtual clock, stepped as the link thread steps: after every byte that
arrives, else every read timeout (20 ms), and at the next deadline in flight.

`FailsafeSearch` is a hypothesis RuleBasedStateMachine over it. Its rules are what
a bench team and a bad cable do: arm, disarm, move any servo (the throttle too),
STOP, close (and a new console on the same board), pull the cable and plug it
back (the board keeps its state; the pilot may take over meanwhile), a board
silent for a while, the safety pilot's switch, the next N replies corrupted / 0xFF
/ dropped / late, the next N servo commands damaged (0xFD), time passing, and the
pre-flight's probes (what the board holds, read, then re-sent while DISARMED). After
every step its invariants hold:
(a) whenever the console is not ARMED and the board has been in AUTO and
    answering cleanly for 1 s (from its first clean answer, and since the console
    last commanded anything), the board's outputs are the failsafe values;
(b) the console never says the failsafe is done (nothing owed, on the mode bar's
    words too) while the board does not hold it;
(c) a board that has answered cleanly for 1 s is never shown as NO RESPONSE;
and while anything is owed, no servo command but the failsafe goes out (reads may).

`COVERAGE` counts the rules fired and the states reached, for bench/failsafe_search.py.
"""

from __future__ import annotations

import math
from collections import Counter

from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, precondition, rule

from emulator import BoardConfig, BoardModel, Mode
from emulator.faults import Once
from fap_console.client import ClientCore, ReadMark
from fap_console.client.scheduler import Origin, Outgoing
from fap_console.config import ConsoleConfig
from fap_console.errors import LossKind
from fap_console.protocol import ErrorCode, FastWrite, RequestDecoder, SetServo
from fap_console.state import ArmState, LinkState
from fap_console.tui.widgets.mode import debt_text

CONFIG = ConsoleConfig(poll_hz=10, boot_wait=0)
FAILSAFE = CONFIG.failsafe
FAILSAFE_FRAMES = {SetServo(i + 1, v) for i, v in enumerate(FAILSAFE)}
STICKS = (40, 200, 150, 90)
"""The safety pilot's sticks: away from every failsafe value, so MANUAL shows."""
READ_TIMEOUT = 0.02
"""The link thread's tick when nothing arrives (link.READ_TIMEOUT)."""
CLEAN = 1.0
"""Seconds of clean answers (and AUTO, for (a)) before the invariants apply."""
MAX_LATE = 0.8
CLOSE_WAIT = 1.5

COVERAGE: Counter[str] = Counter()
"""Rules fired ("rule NAME") and states reached ("state ARM/LINK/CONTROL/DEBT/MODE")."""


class Line:
    """The core and the board on one virtual clock, stepped as the link thread steps."""

    def __init__(
        self, config: ConsoleConfig = CONFIG, model: BoardModel | None = None, t: float = 0.0
    ) -> None:
        self.events: list[object] = []
        self.core = ClientCore(config, self.events.append, "virtual")
        self.model = model or BoardModel(BoardConfig(rc=STICKS, rc_given=True))
        self.model.reset_link(t)
        self.t = t
        self.up = True
        self.requests = RequestDecoder()
        self.unsent_owed: list[object] = []
        """Servo commands other than the failsafe sent while it was owed (must stay empty)."""
        self.core.link_up(t, t)

    def run(self, seconds: float, each: object = None) -> None:
        end = self.t + seconds
        while True:
            self._tick()
            if callable(each):
                each()
            if self.t >= end:
                return
            nexts = [end, self.t + READ_TIMEOUT]
            due = self.model.next_deadline()
            if due is not None:
                nexts.append(due)
            if self.up and self.core.in_flight:
                nexts.append(self.core.in_flight[0].deadline)
            self.t = min(end, max(min(nexts), self.t + 1e-4))

    def _tick(self) -> None:
        core, model, t = self.core, self.model, self.t
        if not self.up:
            model.advance(t)
            return
        out = core.service(t, t)
        if out:
            frames = self.requests.feed(out)
            if core.failsafe_owed:
                self.unsent_owed += [
                    f
                    for f in frames
                    if isinstance(f, SetServo | FastWrite) and f not in FAILSAFE_FRAMES
                ]
            model.write(out, t)
            core.sent(out, t, t)
        data = model.read(t)
        if data:
            core.received(data, t, t)

    def unplug(self) -> None:
        self.core.link_down("board disconnected: virtual (unplugged)", self.t, self.t)
        self.model.reset_link(self.t)  # the board keeps its state: it has its own power
        self.up = False

    def replug(self) -> None:
        self.model.reset_link(self.t)
        self.requests = RequestDecoder()
        self.up = True
        self.core.link_up(self.t, self.t)

    def close(self) -> None:
        """As BoardClient.close: the failsafe if armed or owed, a bounded wait, then closed."""
        if self.up and self.core.close_failsafe(self.t, self.t):
            deadline = self.t + CLOSE_WAIT
            while self.t < deadline and not self.core.failsafe_settled():
                self.run(0.01)
        if self.up:
            self.core.link_down("closed", self.t, self.t, LossKind.CLOSED)
            self.up = False


class FailsafeSearch(RuleBasedStateMachine):
    """See the module docstring."""

    def __init__(self) -> None:
        super().__init__()
        self.line = Line()
        self.closed = False
        self.silent = False
        self.clean_since = 0.0
        """Since when the line has been clean (no fault striking, cable in)."""
        self.answering_since = math.inf
        """The board's first answer since the line is clean (a silent board is asked
        again only once a second: it answers when it is asked)."""
        self._replies = 0
        self.auto_since = 0.0
        """Since when the board has been in AUTO."""
        self.commanded_at = -math.inf
        """When the console last commanded anything (arming, a servo, a disarm)."""
        self.late_until = -math.inf
        self.read: tuple[ReadMark, tuple[int, ...]] | None = None
        """What the pre-flight read of the board: the client's failsafe count, the values."""
        self._hits = (0, 0)
        """(servo commands damaged, scripted replies still to come) at the last tick."""

    # -- stepping -------------------------------------------------------------------------
    def settle(self, seconds: float = 0.05) -> None:
        self.line.run(seconds, self._watch)

    def _watch(self) -> None:
        """Every tick: whether the line is clean, and when the console last commanded.

        A scripted fault makes the line unclean when it strikes (a damaged command, a
        reply dropped, corrupted, replaced or held back), not while it waits; a late
        reply keeps it unclean until it can have arrived."""
        line, t = self.line, self.line.t
        injector = line.model.injector
        hits = (injector.counters["damaged"], injector.pending)
        struck = hits[0] != self._hits[0] or hits[1] < self._hits[1]
        self._hits = hits
        if struck:
            self.late_until = t + MAX_LATE
        replies = line.model.counters["replies"]
        if not line.up or self.silent or struck or t < self.late_until:
            self.clean_since = t
            self.answering_since = math.inf
        elif replies > self._replies and self.answering_since == math.inf:
            self.answering_since = t
        self._replies = replies
        if line.core.arm is ArmState.ARMED:
            self.commanded_at = t
        if line.model.firmware.mode is Mode.MANUAL:
            self.auto_since = t

    # -- rules ------------------------------------------------------------------------------
    @precondition(lambda self: not self.closed and self.line.up)
    @rule()
    def arm(self) -> None:
        COVERAGE["rule arm"] += 1
        self.line.core.arm_now(self.line.t, self.line.t)
        self.settle()

    @precondition(lambda self: not self.closed)
    @rule()
    def disarm(self) -> None:
        COVERAGE["rule disarm"] += 1
        self.line.core.disarm(self.line.t, self.line.t)
        self.settle()

    @precondition(lambda self: not self.closed and self.line.up)
    @rule(servo=st.integers(1, 4), value=st.integers(0, 255))
    def set_servo(self, servo: int, value: int) -> None:
        COVERAGE["rule set_servo"] += 1
        if servo == 3:
            COVERAGE["rule set_servo (throttle)"] += 1
        self.line.core.set_servo(servo, value, self.line.t, self.line.t)
        self.settle(0.02)

    @precondition(lambda self: not self.closed)
    @rule()
    def stop(self) -> None:
        COVERAGE["rule stop"] += 1
        self.line.core.stop(self.line.t, self.line.t)
        self.commanded_at = self.line.t  # the failsafe: commanded too
        self.settle()

    @precondition(lambda self: not self.closed)
    @rule()
    def close(self) -> None:
        COVERAGE["rule close"] += 1
        self.line.close()
        self.closed = True
        self.settle()

    @precondition(lambda self: self.closed)
    @rule()
    def start_again(self) -> None:
        """A new console on the same board (which kept its state): it knows nothing yet."""
        COVERAGE["rule start again"] += 1
        self.line = Line(model=self.line.model, t=self.line.t)
        self.closed = False
        self.clean_since = self.line.t
        self.answering_since = math.inf
        self.commanded_at = -math.inf
        self.settle()

    @precondition(lambda self: not self.closed and self.line.up)
    @rule(seconds=st.floats(0.1, 4.0), manual=st.booleans())
    def pull_the_cable(self, seconds: float, manual: bool) -> None:
        """Unplugged for a while (the pilot may take over meanwhile), then back."""
        COVERAGE["rule pull the cable"] += 1
        self.line.unplug()
        self.settle(seconds / 2)
        if manual:
            self.line.model.firmware.set_mode(Mode.MANUAL)
        self.settle(seconds / 2)
        self.line.replug()
        self.settle()

    @precondition(lambda self: not self.closed and self.line.up)
    @rule()
    def unplug(self) -> None:
        COVERAGE["rule unplug"] += 1
        self.line.unplug()
        self.settle()

    @precondition(lambda self: not self.closed and not self.line.up)
    @rule()
    def replug(self) -> None:
        COVERAGE["rule replug"] += 1
        self.line.replug()
        self.settle()

    @precondition(lambda self: not self.closed and self.line.up)
    @rule(seconds=st.floats(0.3, 3.0))
    def silence(self, seconds: float) -> None:
        COVERAGE["rule silence"] += 1
        self.line.model.injector.set("drop", 1)
        self.silent = True
        self.settle(seconds)
        self.line.model.injector.set("drop", 0)
        self.silent = False
        self.clean_since = self.line.t

    @precondition(lambda self: not self.closed)
    @rule(manual=st.booleans())
    def switch(self, manual: bool) -> None:
        COVERAGE[f"rule switch to {'MANUAL' if manual else 'AUTO'}"] += 1
        self.line.model.firmware.set_mode(Mode.MANUAL if manual else Mode.AUTO)
        self.settle()

    @precondition(lambda self: not self.closed)
    @rule(
        what=st.sampled_from(list(Once)),
        n=st.integers(1, 4),
        delay=st.floats(0.3, MAX_LATE),
    )
    def next_replies(self, what: Once, n: int, delay: float) -> None:
        COVERAGE[f"rule next {n} replies {what.value}"] += 1
        self.line.model.injector.next_replies(what, n, delay)
        self._hits = (self._hits[0], self.line.model.injector.pending)
        self.settle()

    @precondition(lambda self: not self.closed)
    @rule(n=st.integers(1, 4))
    def noise(self, n: int) -> None:
        COVERAGE["rule noise (0xFD)"] += 1
        self.line.model.injector.set("noise", n)
        self.settle()

    @precondition(lambda self: not self.closed and self.line.up)
    @rule()
    def read_the_board(self) -> None:
        """The pre-flight reads what the board holds, to probe with it (Hands.learn_held)."""
        COVERAGE["rule read the board"] += 1
        self.read = (self.line.core.read_mark, self.line.model.firmware.commanded)

    @precondition(
        lambda self: (
            not self.closed
            and self.line.up
            and self.read is not None
            and self.line.core.arm is not ArmState.ARMED
        )
    )
    @rule(servo=st.integers(1, 4))
    def probe(self, servo: int) -> None:
        """A probe: the value read re-sent while DISARMED (AUTO echoes it, MANUAL refuses
        it); a failsafe since the read makes it one the board no longer holds."""
        COVERAGE["rule probe"] += 1
        assert self.read is not None
        read_at, values = self.read
        frame = SetServo(servo, values[servo - 1])
        probe = Outgoing(
            Origin.EXPLICIT, frame, frame.encode(), expect=frozenset({ErrorCode.SAFETY_PILOT})
        )
        self.line.core.submit(probe, read_at)
        self.settle(0.02)

    @precondition(lambda self: not self.closed)
    @rule(seconds=st.floats(0.01, 3.0))
    def wait(self, seconds: float) -> None:
        COVERAGE["rule wait"] += 1
        self.settle(seconds)

    # -- invariants -------------------------------------------------------------------------
    @invariant()
    def note_state(self) -> None:
        line = self.line
        snap = line.core.snapshot(line.t, None)
        debt = "owed" if snap.owed else "paid"
        mode = line.model.firmware.mode.value
        stale = " (last seen)" if snap.control_seen is not None else ""
        COVERAGE[f"state {snap.arm}/{snap.link}/{snap.control}{stale}/{debt}/{mode}"] += 1

    @invariant()
    def a_disarmed_console_leaves_the_board_on_the_failsafe(self) -> None:
        line = self.line
        if self.closed or line.core.arm is ArmState.ARMED or self.commanded_at == -math.inf:
            return
        since = max(self.answering_since, self.auto_since, self.commanded_at)
        if line.model.firmware.mode is Mode.AUTO and line.t - since >= CLEAN:
            outputs = line.model.firmware.outputs(line.t)
            assert outputs == FAILSAFE, (
                f"t={line.t:.3f}: DISARMED, AUTO and clean since {since:.3f}, "
                f"but the board drives {outputs}"
            )

    @invariant()
    def the_words_never_say_done_while_the_board_does_not_hold_it(self) -> None:
        line = self.line
        core = line.core
        if core.arm is ArmState.ARMED or core.safety.epoch == 0:
            return
        snap = core.snapshot(line.t, None)
        held = line.model.firmware.commanded
        if held != FAILSAFE:
            assert snap.owed, f"t={line.t:.3f}: nothing owed, the board holds {held}"
            assert debt_text(snap).startswith("FAILSAFE OWED"), debt_text(snap)

    @invariant()
    def a_board_that_answers_is_not_shown_silent(self) -> None:
        line = self.line
        if self.closed or not line.up:
            return
        if line.t - self.answering_since >= CLEAN:
            assert line.core.link is not LinkState.NO_RESPONSE, (
                f"t={line.t:.3f}: answering cleanly since {self.answering_since:.3f}, "
                "shown NO RESPONSE"
            )

    @invariant()
    def nothing_but_the_failsafe_while_it_is_owed(self) -> None:
        assert self.line.unsent_owed == []

    @invariant()
    def closing_says_what_is_owed(self) -> None:
        line = self.line
        commanded = line.core.safety.epoch > 0  # the board's power-up values are not ours
        if self.closed and commanded and line.model.firmware.commanded != FAILSAFE:
            assert line.core.failsafe_owed, "closed with the board off the failsafe, nothing owed"
