"""`ClientCore`: the board client's logic, sans-I/O: intents and bytes in, bytes and events out.

No port, thread or clock here: every call gets `now` (monotonic seconds, for
deadlines, round trips and rates) and `wall` (unix seconds, for event stamps),
so the same core runs on the link thread or on virtual time in a test.

One import (`from fap_console.client import ClientCore`); the core owns its
parts, each with its own state and a few public methods, and passes each what it
needs of the others (no part reads or writes another's fields):
- `safety` (safety.py, `SafetyTable`): the arm state and the failsafe debt, as one
  table the core asks; the failsafe's frames, outcomes and reports are glued to
  the wire here;
- `matcher` (matching.py, `Matcher`): replies matched to requests, timeouts, the
  quiet guard, late replies, returned as outcomes this module acts on;
- `control_rules` (control.py, `ControlRules`): who has control, probes, the
  values the board holds, adopted read-backs;
- `writes` (writes.py, `Writes`): the commanded values, latest-value-wins writes,
  re-sends, polls, the next frame;
- `sched` (scheduler.py, `Scheduler`): the priority queues, changed only through
  its methods;
- `boot` (boot.py, `Boot`): the wait for a first answer after each open, and the
  latency advice;
- messages.py: every sentence.
What is left here: the link state, the counters, the decoder and the glue.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

from .. import errors
from ..config import ConsoleConfig
from ..errors import CorruptReply, EchoMismatch, FapError, LinkDown, LossKind, RequestTimeout
from ..events import ArmChanged, ClientEvent, FailsafeNews, LinkChanged, Problem, Traffic
from ..protocol import (
    SERVO_COUNT,
    ErrorCode,
    ErrorReply,
    FastReadReply,
    FastWrite,
    ReadIn,
    ReadInReply,
    Reply,
    ReplyDecoder,
    SetServo,
    Skipped,
    echo_of,
)
from ..protocol.words import mismatch_words
from ..state import ArmState, Control, Counters, ErrorKind, LinkState, ServoView, Snapshot
from . import messages, safety
from .boot import Boot
from .control import ControlRules
from .deadman import Deadman, Fire, Warn
from .matching import Late, Matched, Matcher, Pending, is_write, reply_length, servos_of
from .messages import Corruption
from .safety import (
    Corrupted,
    Debt,
    Echoed,
    Event,
    FailsafeFrame,
    Garble,
    NotSent,
    Outcome,
    ReadMark,
    Refused,
    Report,
    SafetyTable,
    Silence,
    Unanswered,
)
from .scheduler import Origin, Outgoing, Scheduler
from .stats import RttStats, WireMeter
from .writes import Writes

UP = (LinkState.CONNECTED, LinkState.NO_RESPONSE)
"""Link states in which frames go out."""

TICK = 0.02
"""Seconds between the link thread's services when no due time is known exactly."""
DUE_SLACK = 0.0005
"""Seconds the link thread wakes after a due time, so that `service` finds it due
(`now - then < period` in floating point can miss it by a hair)."""
IDLE_WAIT = 0.1
"""The longest the link thread waits without a service in the calm state (see
`ClientCore.next_service`): the dead-man's count, the control word's freshness (2 s),
the wire share shown: none needs a finer clock."""

_PERSON_ASKED = frozenset({Event.ARM, Event.DISARM, Event.STOP, Event.CLOSE})
"""Events after which the board may still be known to hold the failsafe (a lost or
silent link says nothing of what a board, perhaps reset, holds)."""

_GARBLES: dict[ErrorCode | None, Garble] = {
    ErrorCode.CHECKSUM: Garble.CHECKSUM,
    ErrorCode.GENERAL: Garble.GENERAL,
}


@dataclass(eq=False)
class _FailsafeOut(Outgoing):
    """A failsafe frame on its way, with the debt it is to pay."""

    debt: FailsafeFrame | None = None


def outcome_of(
    req: SetServo, reply: Reply | None, error: BaseException | None, lost: Silence
) -> Outcome:
    """What a failsafe frame got, as the safety table counts it (only its echo pays);
    `lost`: what a frame the link's end cut off got (the link lost, or the port closed)."""
    if error is None and reply == echo_of(req):
        return Echoed()
    if isinstance(reply, ErrorReply):
        if reply.kind is ErrorCode.SAFETY_PILOT:
            return Refused()
        return Corrupted(_GARBLES.get(reply.kind, Garble.UNKNOWN_CODE))
    if isinstance(error, EchoMismatch) or (error is None and reply is not None):
        return Corrupted(Garble.WRONG_ECHO)
    if isinstance(error, CorruptReply):
        return Corrupted(Garble.CORRUPT_REPLY)
    if isinstance(error, errors.NotSent):
        return NotSent()
    if isinstance(error, LinkDown):
        return Unanswered(lost)
    return Unanswered(Silence.TIMEOUT)


class ClientCore:
    """State and decisions of one board client; see the module docstring."""

    def __init__(
        self,
        config: ConsoleConfig,
        emit: Callable[[ClientEvent], None],
        port: str = "",
        polling: bool | None = None,
    ) -> None:
        self.config = config
        self.port = port
        self._emit = emit
        self.seq = 0
        self.view_seq = 0
        """Grows with `seq` on every change but those a view shows at its own pace (the
        traffic's counts and frames, the wire share, a round trip: `_counted`; a new
        read-back value alone, which `readback` shows; a refused probe counted)."""
        self.link = LinkState.CONNECTING
        self.link_detail = ""
        self.safety = SafetyTable(config.failsafe, config.probe_hz)
        """The arm state and the failsafe debt: the table every rule asks (safety.py)."""
        self.sched = Scheduler()
        self.matcher = Matcher(config.baud)
        self.writes = Writes(
            self.sched,
            self.matcher,
            config.poll_hz,
            config.poll_hz > 0 if polling is None else polling,
        )
        """The commanded values and the frames that carry them (writes.py)."""
        self.control_rules = ControlRules(
            config.probe_hz,
            self.safety,
            self.sched,
            self.matcher,
            self.writes,
            emit,
            self._problem,
            self._changed,
        )
        """Who has control, and what the board holds (control.py)."""
        self._decoder = ReplyDecoder()
        self._unsent: list[Outgoing] = []
        self.rtt = RttStats()
        self.wire = WireMeter(config.baud)
        self.tx_bytes = self.rx_bytes = self.tx_frames = self.rx_frames = 0
        self.errors: dict[ErrorKind, int] = {}
        self.expected_errors: dict[ErrorKind, int] = {}
        """Error answers requests were sent to get (Outgoing.expect): not in `errors`."""
        self.garbage_bytes = 0
        self.failsafe_outcome: str | None = None
        """The outcome line of the latest failsafe round, once every frame of it is answered."""
        self._wall = 0.0
        """The wall time of the latest call, for events raised where none is passed."""
        self._now = 0.0
        """The monotonic time of the latest call, for outcomes reached in a callback."""
        self._judged: float | None = None
        """The wall time deadlines were last judged (`_expire`)."""
        self._timeouts_in_row = 0
        self._rx_at = -math.inf
        """When the board last sent any byte."""
        self._share = 0.0
        self._fail_why = Silence.LINK_LOST
        """What a frame that `fail_all` ends got: the link lost, or the port closed."""
        self._loss = LossKind.CLOSED
        """Why the link went down last (the link words a LOST one itself)."""
        self.deadman = Deadman(0)
        """The operator-presence check (off until a person's view asks: `watch_operator`),
        ticked by `service` on the link thread, so a UI that cannot run still STOPs."""
        self.deadman_warning: str | None = None
        self.boot = Boot(config.boot_wait, config.baud, port)
        """The wait for a first answer after each open, and the latency advice (boot.py)."""

    @property
    def arm(self) -> ArmState:
        """Armed or not: the safety table's (nothing else changes it)."""
        return self.safety.arm

    @property
    def commanded(self) -> list[int | None]:
        """The latest value asked of each servo (the writes' own; a copy)."""
        return self.writes.commanded

    @property
    def polling(self) -> bool:
        return self.writes.polling

    @property
    def fast_write(self) -> bool:
        return self.writes.fast_write

    @property
    def control(self) -> Control:
        """Who has control, as the evidence shows (control.py's)."""
        return self.control_rules.control

    @property
    def acknowledged(self) -> list[int | None]:
        return list(self.control_rules.acknowledged)

    @property
    def readback(self) -> list[int | None]:
        return list(self.control_rules.readback)

    @property
    def in_flight(self) -> deque[Pending]:
        """Requests on the wire, oldest first (the matcher's window)."""
        return self.matcher.in_flight

    # -- helpers every rule uses ----------------------------------------------------
    def _changed(self) -> None:
        self.seq += 1
        self.view_seq += 1

    def _counted(self) -> None:
        """A change only of the traffic's figures (bytes and frames counted, the wire
        share, a round trip, Traffic events): `seq` grows, `view_seq` does not."""
        self.seq += 1

    def _view_key(self) -> tuple[object, ...]:
        """What a reply may change that a view shows and no rule bumps `view_seq` for
        (but the read-back values, and the count of refused probes, a figure like the
        traffic's: see `view_seq`)."""
        ctl = self.control_rules
        return (
            ctl.readback_stale,
            tuple(ctl.acknowledged),
            tuple(self.writes.commanded),
            self.safety.unpaid,
        )

    def _count(self, kind: ErrorKind, n: int = 1) -> None:
        self.errors[kind] = self.errors.get(kind, 0) + n

    def _problem(self, wall: float, kind: ErrorKind, message: str, expected: bool = False) -> None:
        if expected:
            self.expected_errors[kind] = self.expected_errors.get(kind, 0) + 1
        else:
            self._count(kind)
        self._emit(Problem(wall, kind, message, expected))
        self._changed()

    def _set_link(
        self, wall: float, state: LinkState, detail: str, loss: LossKind | None = None
    ) -> None:
        if state is self.link and detail == self.link_detail:
            return
        self.link, self.link_detail = state, detail
        if state in (LinkState.NO_RESPONSE, LinkState.DISCONNECTED):
            self.control_rules.stale_readbacks()
        self._emit(LinkChanged(wall, state, detail, loss))
        self._changed()

    def _link_down_error(self, detail: str) -> LinkDown:
        return LinkDown(messages.link_down_error(detail, self._loss is LossKind.LOST), self._loss)

    def _resolve(self, out: Outgoing, reply: Reply | None, error: BaseException | None) -> None:
        if out.done is not None:
            out.done(reply, error)

    # -- intents: arming and the failsafe (the table decides) ----------------------
    def arm_now(self, now: float, wall: float) -> bool:
        """Arm from the failsafe values (sent first); False if the link is not up."""
        self._at(now, wall)
        if self.safety.armed:
            return True
        if not self.safety.can_arm(self.link):
            self._problem(wall, ErrorKind.REFUSED, messages.cannot_arm(self.link))
            return False
        self._safety_event(Event.ARM, now, wall, messages.ARMED, FailsafeNews.SENDING)
        return True

    def disarm(self, now: float, wall: float, reason: str = messages.DISARMED_BY_USER) -> None:
        """Disarm: no command of ours is left standing, so the failsafe goes out too."""
        self._at(now, wall)
        if self.safety.armed:
            self._safety_event(Event.DISARM, now, wall, reason, FailsafeNews.SENDING)

    def stop(
        self, now: float, wall: float, reason: str = messages.STOP_REASON, action: str = "STOP"
    ) -> None:
        """Failsafe values ahead of everything queued, then disarm.

        Queued explicit writes are cancelled too (they would move servos after
        the failsafe); queued reads stay. With the link down the failsafe is owed
        and goes first on the next link (`action` names it in the reason).
        """
        self._at(now, wall)
        news = FailsafeNews.SENDING
        if not self._port_open:
            reason, news = messages.no_failsafe_sent(action, self.link), FailsafeNews.NOT_SENT
        for out in self.sched.take_explicit_writes():
            self._resolve(out, None, FapError("cancelled by STOP"))
        self._safety_event(Event.STOP, now, wall, reason, news)

    def close_failsafe(self, now: float, wall: float) -> bool:
        """The client is closing: the failsafe if armed, else what is still owed, at once
        (polling off first, so it is the last word). True if anything goes out."""
        self._at(now, wall)
        self.set_polling(False, now)
        armed = self.safety.armed
        if not armed and not self.safety.owed:
            return False
        if not self._port_open:
            reason, news = messages.no_failsafe_sent("closing", self.link), FailsafeNews.NOT_SENT
        else:
            reason, news = messages.closing(self.port, armed), FailsafeNews.SENDING
        if armed:
            for out in self.sched.take_explicit_writes():
                self._resolve(out, None, FapError("cancelled: the console is closing"))
        self._safety_event(Event.CLOSE, now, wall, reason, news)
        return self._port_open

    # -- intents: servo values, polls, explicit requests (writes.py keeps the rules) ----
    def set_servo(self, servo: int, value: int, now: float, wall: float) -> bool:
        """Ask for servo 1-4 at `value`; False (and nothing sent) while disarmed."""
        SetServo(servo, value)  # raises ValueError on a bad servo or value
        if not self.safety.armed:
            self._problem(wall, ErrorKind.REFUSED, messages.not_sent_disarmed(servo, value))
            return False
        self.writes.command(servo, value)
        self._changed()
        return True

    def set_fast_write(self, on: bool) -> None:
        if self.writes.set_fast_write(on):
            self._changed()

    def set_polling(self, on: bool, now: float) -> None:
        if self.writes.set_polling(on, now):
            self._changed()

    def read_once(self) -> None:
        """One read-back now: 0x06 for servos 1-3 and 0x04 for servo 4."""
        self.writes.read_once()

    def submit(self, out: Outgoing, read_at: ReadMark | None = None) -> None:
        """An explicit request (bypasses arming); fails at once if the link is down.

        `read_at`: `read_mark` when the values `out` re-sends were read from the board (a
        probe). A failsafe owed since then, or while they were read, may have changed what
        the board holds, so re-sending them could move a servo away from it (a STOP while
        the pre-flight probed): not sent."""
        if self.link is LinkState.DISCONNECTED:
            self._resolve(out, None, self._link_down_error(self.link_detail))
            return
        if read_at is not None and not self.safety.still_held(read_at):
            why = messages.stale_probe(out.frame, while_owed=read_at.owed)
            self._resolve(out, None, errors.NotSent(why))
            return
        self.sched.add_explicit(out)

    def watch_operator(self, timeout: float) -> None:
        """A person at a terminal stands behind this client: armed and no `operator` for
        `timeout` s, it STOPs (0: off). Checked by `service`, on the link thread."""
        self.deadman = Deadman(timeout)
        self._changed()

    def operator(self, now: float) -> None:
        """The person at the terminal did something (a key, a click, a paste)."""
        self.deadman.operator(now)

    @property
    def read_mark(self) -> ReadMark:
        """Take it just before reading values a probe will re-send (`submit`'s `read_at`):
        the failsafe's epoch (STOP, arming, disarming, the dead-man, a lost link, closing
        each start one) and whether it was owed then."""
        return self.safety.mark()

    @property
    def failsafe_owed(self) -> bool:
        """The board may hold a command the console no longer stands behind."""
        return self.safety.owed

    def failsafe_settled(self) -> bool:
        """On closing: nothing more worth waiting for (paid, refused, or a silent board)."""
        return self.safety.settled(self._silent(self._now))

    def cancel_queued_writes(self, error: FapError) -> int:
        """End the explicit writes not yet on the wire with `error` (never sent); how many."""
        taken = self.sched.take_explicit_writes()
        for out in taken:
            self._resolve(out, None, error)
        if taken:
            self._changed()
        return len(taken)

    def fail_all(
        self, error: FapError, why: Silence = Silence.LINK_LOST, wall: float | None = None
    ) -> None:
        """End every queued and in-flight request with `error` (closing, link lost).

        A failsafe frame on the wire ends `Unanswered(why)`; one still queued `NotSent`.
        """
        self._fail_why = why
        if wall is not None:
            self._wall = wall
        for p in self.in_flight:
            self._report_garbage(p)
        pending = [p.out for p in self.in_flight]
        self.in_flight.clear()
        queued = self.sched.take_all()
        self._unsent.clear()
        for out in pending:
            self._resolve(out, None, error)
        for out in queued:
            unsent = out.origin is Origin.FAILSAFE
            self._resolve(out, None, errors.NotSent(str(error)) if unsent else error)

    # -- the link thread ----------------------------------------------------------
    def link_up(self, now: float, wall: float) -> None:
        self._at(now, wall)
        self._decoder = ReplyDecoder()
        self._timeouts_in_row = 0
        self.matcher.reset()
        self.writes.poll_from(now)
        self._set_link(wall, self.boot.opened(now), "")  # CONNECTING until the board answers

    def link_down(
        self, detail: str, now: float, wall: float, kind: LossKind = LossKind.LOST
    ) -> None:
        """The link is down; `kind` says why (LOST: `detail` is the link's own sentence)."""
        self._at(now, wall)
        self._loss = kind
        self.boot.ended()
        armed = self.safety.armed
        closed = kind is LossKind.CLOSED
        self.fail_all(
            self._link_down_error(detail), Silence.CLOSED if closed else Silence.LINK_LOST
        )
        self._decoder = ReplyDecoder()
        reason = messages.LINK_LOST_ARMED if armed else None
        self._safety_event(Event.LINK_LOST, now, wall, reason, port_open=False)
        self.control_rules.link_lost(now, wall)
        if self.link is not LinkState.DISCONNECTED:
            self._count(ErrorKind.DISCONNECT)
            self._emit(Problem(wall, ErrorKind.DISCONNECT, detail, loss=kind))
        self._set_link(wall, LinkState.DISCONNECTED, detail, kind)

    def service(self, now: float, wall: float) -> bytes:
        """Expire deadlines, then hand out as many frames as the window allows."""
        self._at(now, wall)
        self._expire(now, wall)
        self.control_rules.check_staleness(now)
        self._check_deadman(now, wall)
        share = round(self.wire.share(now), 3)
        if share != self._share:
            self._share = share
            self._counted()
        booting, missed = self.boot.still_waiting(now)
        if missed is not None:
            self._set_link(wall, LinkState.NO_RESPONSE, missed)
        if self.link not in UP and not booting:
            return b""
        self._failsafe_round(now, wall)
        if not booting:
            self.writes.schedule_poll(now)
        # After a timeout nothing goes until the line is quiet (a late reply could be
        # taken for the next answer) but a failsafe a person asked for: its echo names
        # servo and value. While the board has not answered since the port opened, or
        # the failsafe is owed to a silent board, nothing but failsafe frames goes; owed
        # to a board that answers, its read-back polls go too (they move nothing, and
        # keep the read-backs and the control word current), never a servo command.
        guard = self.matcher.guarding(now)
        owed = self.safety.owed
        silent = self.link is LinkState.NO_RESPONSE
        failsafe_only = guard or booting or (owed and silent)
        out = bytearray()
        while len(self.in_flight) < self.config.window:
            o: Outgoing | None
            if guard and not self.safety.urgent:
                o = None
            else:
                o = self.writes.next_frame(
                    now,
                    self.safety.armed,
                    self.control_rules.probe,
                    failsafe_only=failsafe_only,
                    owed=owed,
                )
            if o is None and booting:
                o = self.boot.probe(now, not self.in_flight and not self.matcher.guarding(now))
            if o is None:
                break
            self.put_on_wire(o, now)
            out += o.data
        return bytes(out)

    def quiet(self, now: float, late: bool = True) -> bool:
        """No exchange under way at `now`: nothing on the wire awaits its reply, no reply
        is half read and (`late`) no late one may still come (the guard after a
        timeout). What comes next answers only what is sent from now on."""
        if self.in_flight or self._decoder.pending:
            return False
        return not (late and self.matcher.guarding(now))

    @property
    def window_free(self) -> bool:
        """A frame handed out now would go on the wire at once: the window has room."""
        return len(self.in_flight) < self.config.window

    @property
    def rx_wanted(self) -> int:
        """Bytes to come before the reply decoder can complete a frame (fewer, in any
        chunks, complete none: `ReplyDecoder.wanted`); with nothing held and a request
        on the wire, the length of its answer (a 0x06 poll's 5 bytes in one read, not 3
        and then 2: one wake-up and one service fewer a poll). An answer shorter than
        that (an error) ends the read at the port's timeout, or at a wake."""
        decoder = self._decoder
        if decoder.pending or not self.in_flight:
            return decoder.wanted
        return max(decoder.wanted, reply_length(self.in_flight[0].out.frame))

    def next_service(self, now: float) -> float:
        """Seconds from `now` the link thread may wait for a byte before `service` has
        anything to do by time alone (an intent, a STOP, a close wake it sooner).

        Exact only in the calm state (the link up, the board answering, no boot wait,
        no guard, nothing owed, nothing queued that the window has room for): then the
        next poll, the replies' deadlines, the next probe while armed, and at most
        IDLE_WAIT (the dead-man, the control word's freshness, the wire share: none of
        them finer than that). In any other state, or with a due time already past,
        the old tick, TICK."""
        if (
            self.link is not LinkState.CONNECTED
            or self.boot.waiting
            or self.safety.owed
            or (self.sched.pending() and len(self.in_flight) < self.config.window)
            or self.matcher.guarding(now)
        ):
            return TICK
        due = min(now + IDLE_WAIT, self.writes.poll_due())
        for p in self.in_flight:  # an explicit request's own timeout may be the shorter
            due = min(due, p.deadline)
        if self.safety.armed:
            due = min(due, self.control_rules.probe_due())
        wait = due - now
        return wait + DUE_SLACK if wait > 0 else TICK

    def put_on_wire(self, out: Outgoing, now: float) -> None:
        """`out` goes on the wire at `now`: into the matcher's window with its deadline; its
        traffic event comes with the next `sent` (`service` calls it; a mirror too)."""
        self.matcher.send(out, now)
        self.writes.on_wire(out, now)
        self._unsent.append(out)

    def commanded_by(self, frame: SetServo | FastWrite, fast_write: bool | None) -> None:
        """A write that went out (a recorded one) commands its values; `fast_write` what it
        shows of fast write (None: nothing)."""
        self.writes.commanded_by(frame, fast_write)

    def forget_close(self) -> None:
        """The DISCONNECT just counted was the client closing the link: not an error."""
        if self.errors.get(ErrorKind.DISCONNECT):
            self.errors[ErrorKind.DISCONNECT] -= 1
            if not self.errors[ErrorKind.DISCONNECT]:
                del self.errors[ErrorKind.DISCONNECT]

    def noted_problem(self, wall: float, kind: ErrorKind, message: str) -> None:
        """A problem another part saw (a capture's note of the console's refusals)."""
        self._problem(wall, kind, message)

    @property
    def readback_at(self) -> tuple[float, ...]:
        """When each servo's read-back was last read (monotonic seconds)."""
        return self.control_rules.readback_at

    def bump(self) -> None:
        """Something a view shows changed outside the core (a replay's arm note): `seq` grows."""
        self._changed()

    def sent(self, data: bytes, now: float, wall: float) -> None:
        self.tx_bytes += len(data)
        self.wire.add(now, len(data))
        self.matcher.written(self._unsent, now)
        for o in self._unsent:
            self.tx_frames += 1
            self._emit(Traffic(wall, "tx", o.data, o.frame))
        self._unsent.clear()
        self._counted()

    @property
    def closed_by_client(self) -> bool:
        """The link is down because the client closed it (not a link loss)."""
        return self.link is LinkState.DISCONNECTED and self._loss is LossKind.CLOSED

    @property
    def unsent(self) -> tuple[Outgoing, ...]:
        """The frames `service` handed out whose bytes are not yet reported `sent`."""
        return tuple(self._unsent)

    def judged_before(self, now: float) -> float | None:
        """When (wall time) deadlines were last judged, if the oldest request's deadline
        has passed since: bytes fed at `now` are judged by then, not by `now` (they came
        before the next judgment, which will find its request answered)."""
        if self.in_flight and self.in_flight[0].deadline < now:
            return self._judged
        return None

    def received(self, data: bytes, now: float, wall: float) -> None:
        self._at(now, wall)
        self.rx_bytes += len(data)
        self._rx_at = now
        self.matcher.received(now)
        view_seq, key = self.view_seq, self._view_key()
        stray = not self.in_flight
        for ev in self._decoder.feed(data):
            if isinstance(ev, Skipped):
                self._garbage(wall, ev.data)
                stray = True
            else:
                self.rx_frames += 1
                self._emit(Traffic(wall, "rx", ev.encode(), ev))
                answered = self._answer(ev, now, wall)  # type: ignore[arg-type]  # a ReplyDecoder's
                stray = stray or not answered
        if stray:
            self.matcher.stray(now)
        if self.view_seq == view_seq and self._view_key() == key:
            self._counted()  # the counts, the round trip, Traffic, read-backs: nothing else
        else:
            self._changed()

    def guard_time(self) -> float:
        """Seconds of quiet line wanted after a timeout before the next request goes out."""
        return self.matcher.guard_time()

    def auto_timeout(self, out: Outgoing, ahead: int = 0) -> float:
        """Seconds to wait for the reply: wire time at the baud, a few round trips, a margin."""
        return self.matcher.auto_timeout(out, ahead)

    def console_problem(self, wall: float, message: str) -> None:
        """The console's own trouble (its capture file), logged and counted as such."""
        self._problem(wall, ErrorKind.CONSOLE, message)
        self._changed()

    # -- observation --------------------------------------------------------------
    def snapshot(self, now: float, capture_path: str | None) -> Snapshot:
        ctl = self.control_rules
        old = ctl.old_readbacks(self.config.poll_hz)
        servos = tuple(
            ServoView(
                name=cfg.name,
                range=cfg.range,
                failsafe=cfg.failsafe,
                commanded=self.commanded[i],
                acknowledged=ctl.acknowledged[i],
                readback=ctl.readback[i],
                readback_old=old[i],
            )
            for i, cfg in enumerate(self.config.servos)
        )
        return Snapshot(
            seq=self.seq,
            port=self.port,
            baud=self.config.baud,
            link=self.link,
            link_detail=self.link_detail,
            control=ctl.control,
            arm=self.arm,
            servos=servos,
            rtt=self.rtt.view(),
            counters=Counters(
                self.tx_bytes,
                self.rx_bytes,
                self.tx_frames,
                self.rx_frames,
                dict(self.errors),
                self.garbage_bytes,
                ctl.probe_refusals,
                dict(self.expected_errors),
            ),
            wire_share=self.wire.share(now),
            polling=self.polling,
            poll_hz=self.config.poll_hz,
            fast_write=self.fast_write,
            capture_path=capture_path,
            control_timeline=tuple(ctl.timeline),
            readback_stale=ctl.readback_stale,
            owed=self.safety.unpaid,
            deadman_warning=self.deadman_warning,
            control_seen=ctl.control_seen,
        )

    def _check_deadman(self, now: float, wall: float) -> None:
        verdict = self.deadman.tick(now, self.safety.armed)
        warning = verdict.text if isinstance(verdict, Warn) else None
        if warning != self.deadman_warning:
            self.deadman_warning = warning
            self._changed()
        if isinstance(verdict, Fire):
            self.stop(now, wall, verdict.reason)

    # -- the failsafe, glued to the wire ----------------------------------------------
    @property
    def _port_open(self) -> bool:
        return self.link in UP or self.boot.waiting

    def _at(self, now: float, wall: float) -> None:
        self._now, self._wall = now, wall

    def _safety_event(
        self,
        event: Event,
        now: float,
        wall: float,
        reason: str | None,
        news: FailsafeNews | None = None,
        port_open: bool | None = None,
    ) -> None:
        """Put `event` through the table and act on its row; `reason` goes out as an
        ArmChanged line, `news` saying what it tells of the failsafe."""
        was_armed = self.safety.armed
        open_ = self._port_open if port_open is None else port_open
        held = self._held_at_failsafe() if event in _PERSON_ASKED else frozenset()
        row = self.safety.handle(event, port_open=open_, held=held)
        if was_armed and not self.safety.armed:
            self.sched.drop_writes()
            self.control_rules.disarmed()
        if row.debt is Debt.OWE:
            self.sched.replace_failsafe([])  # an older debt's frames not yet sent: withdrawn
            self.writes.failsafe(self.config.failsafe)
        if reason is not None:
            self._emit(ArmChanged(wall, self.safety.arm, reason, news))
        if open_:
            self._failsafe_round(now, wall)
        self._changed()

    def _silent(self, now: float) -> bool:
        """The board answers nothing: NO RESPONSE, and no byte from it for OWED_RETRY (a
        board whose answers were taken for late ones is answering: its debt goes again
        soon, not once a second)."""
        return self.link is LinkState.NO_RESPONSE and now - self._rx_at > safety.OWED_RETRY

    def _held_at_failsafe(self) -> frozenset[int]:
        """Servos the board is known to hold at their failsafe value: echoed (or adopted)
        since the link came up, and no write to them on the wire or queued since."""
        busy = {i for p in self.in_flight if is_write(p.out.frame) for i in servos_of(p.out.frame)}
        busy |= {i for o in self.sched.explicit for i in servos_of(o.frame)}
        busy |= {i for o in self.sched.explicit if o.frame is None for i in range(SERVO_COUNT)}
        return frozenset(
            i
            for i, value in enumerate(self.config.failsafe)
            if self.control_rules.held(i) == value and i not in busy
        )

    def _failsafe_round(self, now: float, wall: float) -> None:
        """Queue the unpaid frames when the table says a round is due and it may go:
        urgent ones at once, the rest once the board answers and the line is quiet."""
        if not self._port_open or not self.safety.due(now, self._silent(now)):
            return
        if not self.safety.urgent and (self.boot.waiting or self.matcher.guarding(now)):
            return
        frames = self.safety.take_round()
        if self.safety.announce:
            self._emit(ArmChanged(wall, self.safety.arm, messages.OWED, FailsafeNews.SENDING))
        outs: list[Outgoing] = []
        for frame in frames:
            req = SetServo(frame.servo + 1, frame.value)

            def done(
                reply: Reply | None,
                error: BaseException | None,
                frame: FailsafeFrame = frame,
                req: SetServo = req,
            ) -> None:
                outcome = outcome_of(req, reply, error, self._fail_why)
                report = self.safety.answered(frame, outcome, self._now)
                if report is not None:
                    self._report(report)

            outs.append(_FailsafeOut(Origin.FAILSAFE, req, req.encode(), done, debt=frame))
        self.sched.replace_failsafe(outs, keep_writes=True)
        self._changed()

    def _report(self, report: Report) -> None:
        line = messages.failsafe_line(report.subject, report.outcomes, self.port)
        self.failsafe_outcome = line
        if not report.repeat:
            news = FailsafeNews.OUTCOME
            self._emit(
                ArmChanged(
                    self._wall,
                    self.safety.arm,
                    line,
                    news,
                    report.subject,
                    report.confirmed,
                    report.refused,
                )  # fmt: skip
            )
        self._changed()

    # -- acting on what matching decided --------------------------------------------
    def _garbage(self, wall: float, data: bytes, during: Pending | None = None) -> None:
        """Skipped bytes; they came while `during` (default: the oldest request) waited.

        With a request waiting, the run is reported when that request ends: as
        garbage if a good reply answers it, else as part of one corrupted reply.
        """
        self.garbage_bytes += len(data)
        self._emit(Traffic(wall, "rx", data, Skipped(data)))
        p = during if during is not None else (self.in_flight[0] if self.in_flight else None)
        if p is None:
            self._garbage_problem(wall, data)
        else:
            p.add_skipped(wall, data)

    def _garbage_problem(self, wall: float, data: bytes) -> None:
        # One event per run, like every other kind; the bytes are counted apart.
        self._problem(wall, ErrorKind.GARBAGE, messages.skipped(data))

    def _report_garbage(self, p: Pending) -> None:
        """`p` ended with a good reply (or none is coming): its skipped runs were garbage."""
        for wall, data in p.garbage:
            self._garbage_problem(wall, data)
        p.garbage.clear()

    def expire(self, now: float, wall: float) -> None:
        """End what timed out by `now` (`service` does it first; a mirror calls it alone)."""
        self._at(now, wall)
        self._expire(now, wall)

    def _expire(self, now: float, wall: float) -> None:
        self._judged = wall
        while (p := self.matcher.expired(now)) is not None:
            if not self.in_flight:
                # Whatever part of a reply came in is stale now: start the next
                # exchange clean. (With requests still in flight it may be theirs.)
                for ev in self._decoder.flush():
                    if isinstance(ev, Skipped):  # flush() returns nothing else
                        self._garbage(wall, ev.data, p)
            ms = (p.deadline - p.sent_at) * 1000
            silent = self.matcher.timed_out(p, now)
            self._unanswered(p, wall, f" within {ms:.0f} ms")
            # Its reply may still come: hold the next request until the line is quiet.
            if not silent:
                continue
            if p.out.origin is Origin.BOOT:
                waiting = self.boot.unanswered(self.link)  # expected: not a timeout in a row
                if waiting is not None:
                    self._set_link(wall, *waiting)
                continue
            self._timeouts_in_row += 1
            if (
                self._timeouts_in_row >= safety.NO_RESPONSE_AFTER
                and self.link is LinkState.CONNECTED
            ):
                self._set_link(
                    wall, LinkState.NO_RESPONSE, messages.no_response(self._timeouts_in_row)
                )
                # A silent board says nothing about who drives the servos.
                self.control_rules.set_control(now, wall, Control.UNKNOWN)
                reason = messages.NO_RESPONSE_ARMED if self.safety.armed else None
                self._safety_event(Event.SILENT, now, wall, reason)

    def _unanswered(self, p: Pending, wall: float, within: str = "") -> None:
        """End `p` without a valid reply: none came in time (`within`), or it was lost.

        Bytes that came but made no frame make it a corrupted reply, not a timeout.
        A write may still take effect (it may have reached the board), and the
        message says so.
        """
        asked = messages.what(p.out.frame, p.out.data)
        effect = "; the command may still take effect" if is_write(p.out.frame) else ""
        self.control_rules.unconfirmed(p.out)
        if p.out.origin is Origin.BOOT and not p.skipped:
            self._resolve(p.out, None, RequestTimeout(f"no answer to {asked}"))
            return  # the boot wait's own read: expected to go unanswered for a while
        effect += self.boot.hint()
        if p.skipped:
            # Its skipped runs are this one corrupted reply: reported once, here.
            p.garbage.clear()
            bad = Corruption.of(p.skipped_head, p.skipped)
            self._problem(wall, ErrorKind.CORRUPT_REPLY, bad.problem(asked))
            head = f"no valid answer to {asked}{within}"
            error: RequestTimeout = CorruptReply(f"{head} from {self.port}: {bad.why()}{effect}")
        elif within:
            message = f"no answer to {asked}{within}: no reply"
            self._problem(wall, ErrorKind.TIMEOUT, message)
            error = RequestTimeout(f"{message} from {self.port}{effect}")
        else:
            why = messages.LOST_REPLY
            self._problem(wall, ErrorKind.TIMEOUT, f"no answer to {asked}: {why}")
            error = RequestTimeout(f"no answer to {asked} from {self.port}: {why}{effect}")
        self._resolve(p.out, None, error)
        if self.safety.armed and self.control is not Control.SAFETY_PILOT and self.link in UP:
            self.writes.resend(p.out)  # never while disarmed, refused, or with the link down

    def _answer(self, reply: Reply, now: float, wall: float) -> bool:
        """Act on what matching says `reply` is; True if it answered a request in flight."""
        outcome = self.matcher.match(reply, now)
        if isinstance(outcome, Matched):
            for lost in outcome.lost:  # the board already answered a later request
                self._unanswered(lost, wall)
            self._match(outcome.pending, reply, now, wall)
            return True
        if isinstance(outcome, Late):
            self._problem(wall, ErrorKind.UNMATCHED, messages.late(reply, outcome.lateness))
            late = outcome.echo_of
            if late is not None and isinstance(late.out, _FailsafeOut) and late.out.debt:
                # Its own echo, only late: the board holds that failsafe value.
                report = self.safety.paid_late(late.out.debt)
                if report is not None:
                    self._report(report)
            return False
        oldest = outcome.oldest
        asked = None if oldest is None else messages.what(oldest.out.frame, oldest.out.data)
        self._problem(wall, ErrorKind.UNMATCHED, messages.unmatched(reply, asked))
        return False

    def _match(self, p: Pending, reply: Reply, now: float, wall: float) -> None:
        """`reply` answers `p` (already taken out of the window)."""
        self._report_garbage(p)
        req = p.out.frame
        self.writes.answered(p.out, refused=isinstance(reply, ErrorReply))
        self.rtt.add(now - p.sent_at)
        self._timeouts_in_row = 0
        # The board's first answer since the port opened ends the boot wait (CONNECTED).
        slow, ended_wait = self.boot.heard(p, reply, now)
        if slow is not None:
            self._problem(wall, ErrorKind.SLOW, slow)
        if ended_wait or self.link is LinkState.NO_RESPONSE:
            self._set_link(wall, LinkState.CONNECTED, "")
        error: FapError | None = None
        if isinstance(reply, ErrorReply):
            self.control_rules.board_error(p.out, reply, now, wall)
        elif isinstance(req, SetServo | FastWrite):
            if reply == echo_of(req):
                self.control_rules.echoed(req, now, wall)
            else:
                message = f"echo mismatch: {mismatch_words(req, reply)}"
                self._problem(wall, ErrorKind.ECHO_MISMATCH, message)
                self.control_rules.unconfirmed(p.out)
                error = EchoMismatch(message, sent=req, received=reply)
        elif isinstance(reply, ReadInReply) and isinstance(req, ReadIn):
            self.control_rules.read_back(req.index, reply.value, now, wall)
        elif isinstance(reply, FastReadReply):
            for i, v in enumerate(reply.values):
                self.control_rules.read_back(i, v, now, wall)
        self._resolve(p.out, reply, error)
