"""The board client's logic, sans-I/O: intents and bytes in, bytes and events out.

No port, thread or clock here: every call gets `now` (monotonic seconds, for
deadlines, round trips and rates) and `wall` (unix seconds, for event stamps),
so the same core runs on the link thread or on virtual time in a test.

What it decides, in one place: replies matched to requests (in order, by type
and content), timeouts from wire time and the quiet guard after one, echo
verification, latest-value-wins writes through the scheduler, arming and
failsafe, and who has control (AUTO / SAFETY PILOT).

Safety rules kept here:
- the failsafe an arm, STOP or close sends is reported when all four frames
  are answered: confirmed, refused by the safety pilot, or NOT confirmed (why);
- a mode probe re-sends only a value the board holds (acknowledged, else a
  read-back read just before), so in AUTO it moves nothing and in MANUAL it is
  refused; a write that went unconfirmed makes its servo's value unknown;
- while armed and not SAFETY PILOT, an unconfirmed write that is still the
  latest value is sent again (one per timeout); a refused one never is;
- a silent board (NO RESPONSE) or a lost link leaves control UNKNOWN and the
  read-backs stale;
- a link lost (or NO RESPONSE) while ARMED, or while a failsafe is unanswered,
  disarms and owes the failsafe: once the link is up again nothing but failsafe
  frames go out until all four are answered (to a silent board, one batch per
  OWED_RETRY), reported as "link back: failsafe sent, ...".

Matching. The board answers in order, but a reply can be lost, corrupted or
late (after its request was given up). A 0x04 reply does not say which servo
it is for, so the client never lets a late reply answer a later request:
- a reply that cannot answer the oldest request in flight (a read reply while a
  write is oldest) is UNMATCHED and consumes nothing;
- an echo names its servo and value: one that equals a later write in flight
  means the replies before it were lost (those fail at once), one that equals a
  write that timed out is that write's late reply (UNMATCHED);
- after a timeout nothing but failsafe is sent until the line has been quiet
  for a guard (two reply frames + turnaround, longer once late replies have
  been seen), and what arrives meanwhile is counted as late, not matched;
- then, before the next read (whose reply could be mistaken for a late one), a
  sync read of the other kind goes out (0x06 before a 0x04, 0x04 before a
  0x06); only its own kind of reply answers it, and as the board answers in
  order, once it is in no late reply can still be on its way.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TypeGuard

from .config import ConsoleConfig
from .errors import CorruptReply, EchoMismatch, FapError, LinkDown, RequestTimeout
from .events import ArmChanged, ClientEvent, ControlChanged, LinkChanged, Problem, Traffic
from .protocol import (
    SERVO_COUNT,
    Command,
    ErrorCode,
    ErrorReply,
    FastRead,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
    ReadIn,
    ReadInReply,
    Reply,
    ReplyDecoder,
    Request,
    RequestDecoder,
    ServoEcho,
    SetServo,
    Skipped,
    echo_of,
    frame_length,
)
from .protocol.words import frame_hex, mismatch_words, reply_text, request_words
from .scheduler import FAST, Origin, Outgoing, Scheduler, write_frame
from .state import (
    ArmState,
    Control,
    ControlChange,
    Counters,
    ErrorKind,
    LinkState,
    ServoView,
    Snapshot,
)
from .stats import RttStats, WireMeter

REPLY_MARGIN = 0.25
"""Seconds added to every reply deadline: USB-serial latency timers, OS
scheduling and the board's turnaround. A healthy board is far inside it; a
silent one is still reported well within a second."""

WIRE_FACTOR = 3.0
"""Round trips of wire time allowed per request ahead in the window."""

NO_RESPONSE_AFTER = 2
"""Timeouts in a row that make the link NO RESPONSE (one lost reply does not)."""

TIMELINE = 8
"""Control changes kept in `Snapshot.control_timeline`."""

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

PROBE_READ_FRESH = 0.05
"""Seconds a probe's own read-back stays good enough to re-send as the probe."""

LATE_MEMORY = 8
"""Requests that timed out whose replies may still come, and how late recent late
replies were: this many of each are remembered."""

OWED_RETRY = 1.0
"""Seconds between failsafe batches owed to a board that does not answer them."""

LINK_BACK = "link back: failsafe sent,"
"""How the outcome of the failsafe owed after a loss (or NO RESPONSE) starts."""

AGAIN = "failsafe sent again,"
"""... and of the one owed because a failsafe frame (a STOP's, say) got no answer."""

_ERROR_KINDS: dict[ErrorCode | None, ErrorKind] = {
    ErrorCode.GENERAL: ErrorKind.GENERAL,
    ErrorCode.SAFETY_PILOT: ErrorKind.SAFETY_PILOT,
    ErrorCode.CHECKSUM: ErrorKind.CHECKSUM,
}

_UP = (LinkState.CONNECTED, LinkState.NO_RESPONSE)


def _what(frame: Request | None, data: bytes = b"") -> str:
    """A request as the user reads it in a message; raw bytes when it is no single request."""
    return request_words(frame) if frame is not None else f"raw bytes {frame_hex(data)}"


def parse_raw(data: bytes) -> Request | None:
    """The request `data` encodes, or None if it is no single valid request."""
    events = RequestDecoder().feed(data)
    if len(events) == 1 and isinstance(events[0], SetServo | ReadIn | FastWrite | FastRead):
        return events[0]
    return None


def _fits(request: Request, reply: Reply) -> bool:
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


def _reply_length(frame: Request | None) -> int:
    return 5 if isinstance(frame, FastWrite | FastRead) else 3


def _link_down(detail: str) -> LinkDown:
    # The link says "board disconnected: PORT (why)" itself; other details need a lead.
    return LinkDown(
        detail if detail.startswith("board disconnected") else f"link is down: {detail}"
    )


def _is_write(frame: Request | None) -> TypeGuard[SetServo | FastWrite]:
    return isinstance(frame, SetServo | FastWrite)


def _servos_of(frame: Request | None) -> list[int]:
    """Indexes of the servos a write sets."""
    if isinstance(frame, SetServo):
        return [frame.servo - 1]
    if isinstance(frame, FastWrite):
        return list(range(len(frame.values)))
    return []


@dataclass(eq=False)
class _Pending:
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


SKIPPED_SHOWN = 16
"""Skipped bytes quoted in a corrupted-reply message."""


def _corruption(p: _Pending) -> str:
    """What the bytes that came instead of `p`'s reply were, in words."""
    data = p.skipped_head
    shown = data.hex(" ") + (" ..." if p.skipped > len(data) else "")
    for i, b in enumerate(data):
        if (b <= Command.FAST_READ or b == Command.ERROR) and len(data) - i >= frame_length(b):
            return f"the reply had a bad checksum ({shown})"
    n = p.skipped
    return f"{n} byte{'s' if n != 1 else ''} came but made no frame ({shown})"


@dataclass(eq=False)
class _FailsafeBatch:
    """The four failsafe frames an arm, a STOP or a close sent, and how each was answered."""

    subject: str
    """How the outcome line starts: "STOP: failsafe", "failsafe sent to PORT before closing:"."""
    outcomes: dict[int, str] = field(default_factory=dict)
    """Servo index -> "ok", "refused" (0xFE) or why it was not confirmed."""
    unanswered: set[int] = field(default_factory=set)
    """Servos whose frame got no answer at all (timeout, link lost): it may not have arrived."""

    def line(self) -> str:
        """The outcome in one line, once every frame is answered (or given up)."""
        ok = [i for i, o in self.outcomes.items() if o == "ok"]
        refused = [i for i, o in self.outcomes.items() if o == "refused"]
        whys: dict[str, list[int]] = {}
        for i, o in sorted(self.outcomes.items()):
            if o not in ("ok", "refused"):
                whys.setdefault(o, []).append(i)
        if len(ok) == len(self.outcomes):
            return f"{self.subject} confirmed by the board"
        pilot = "refused by the safety pilot (0xFE)"
        if not whys:
            if not ok:
                return f"{self.subject} {pilot}: the servos are where the safety pilot put them"
            return (
                f"{self.subject} {pilot} for {_servos(refused)}: "
                f"{'it is' if len(refused) == 1 else 'they are'} where the safety pilot put them"
            )
        parts = [
            why.format(_servos(servos)) if "{}" in why else f"{why} for {_servos(servos)}"
            for why, servos in whys.items()
        ]
        if refused:
            parts.append(f"{pilot} for {_servos(refused)}")
        return f"{self.subject} NOT confirmed by the board ({'; '.join(parts)})"


def _servos(indexes: list[int]) -> str:
    return "servo " + ", ".join(str(i + 1) for i in sorted(indexes))


def _corruption_line(p: _Pending, what: str) -> str:
    """The one-line Problem for `p`'s corrupted reply (names its kind, so a log adds nothing)."""
    data = p.skipped_head
    shown = data.hex(" ") + (" ..." if p.skipped > len(data) else "")
    if _corruption(p).startswith("the reply had a bad checksum"):
        return f"{ErrorKind.CORRUPT_REPLY.value} to {what} ({shown})"
    n = p.skipped
    return f"no valid reply to {what}: {n} byte{'s' if n != 1 else ''} made no frame ({shown})"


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
        self.link = LinkState.CONNECTING
        self.link_detail = ""
        self.control = Control.UNKNOWN
        self._known_control = Control.UNKNOWN
        """The last control other than UNKNOWN (a hand-back can go through UNKNOWN)."""
        self.arm = ArmState.DISARMED
        self.commanded: list[int | None] = [None] * SERVO_COUNT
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
        self.polling = config.poll_hz > 0 if polling is None else polling
        self.fast_write = False
        self.sched = Scheduler()
        self.in_flight: deque[_Pending] = deque()
        self._decoder = ReplyDecoder()
        self._unsent: list[Outgoing] = []
        self.rtt = RttStats()
        self.wire = WireMeter(config.baud)
        self.tx_bytes = self.rx_bytes = self.tx_frames = self.rx_frames = 0
        self.errors: dict[ErrorKind, int] = {}
        self.garbage_bytes = 0
        self.probe_refusals = 0
        self.timeline: deque[ControlChange] = deque(maxlen=TIMELINE)
        self._next_poll = -math.inf
        self._last_probe = -math.inf
        self._last_evidence = -math.inf
        self._probe_wanted = False
        self._adopt: set[int] = set()
        self._failsafe_batch: _FailsafeBatch | None = None
        self.failsafe_outcome: str | None = None
        """The outcome line of the latest failsafe, once all four frames are answered."""
        self._wall = 0.0
        """The wall time of the latest call, for events raised where none is passed."""
        self._timeouts_in_row = 0
        self._share = 0.0
        self._fail_why = "link lost before {} answered"
        self._owed = False
        """The board may hold commands the console no longer stands behind: only failsafe
        frames go out until a batch of them is answered (module docstring)."""
        self._owed_next = -math.inf
        self._owed_told = False
        self._owed_quiet = False
        self._owed_subject = LINK_BACK
        self.closing = False
        """Set by a closing client: its own failsafe is the last batch, none is owed after it."""
        """A silent owed batch was reported: the next ones to a silent board are not."""
        self._reset_matching()

    def _reset_matching(self) -> None:
        self._guard_from: float | None = None
        """When the last timeout started the quiet guard (None: no guard)."""
        self._last_rx = -math.inf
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

    # -- intents ------------------------------------------------------------------
    def arm_now(self, now: float, wall: float) -> bool:
        """Arm from the failsafe values (sent first); False if the link is not up."""
        self._wall = wall
        if self.arm is ArmState.ARMED:
            return True
        if self.link is not LinkState.CONNECTED:
            # NO RESPONSE too: a board that does not answer cannot be armed for.
            self._problem(wall, ErrorKind.REFUSED, f"cannot arm: link is {self.link}")
            return False
        self.arm = ArmState.ARMED
        self._owed = False  # arming sends the failsafe first: it is that batch
        self._emit(ArmChanged(wall, ArmState.ARMED, "armed: sending failsafe values first"))
        self._queue_failsafe("arming: failsafe")
        self._changed()
        return True

    def disarm(self, now: float, wall: float, reason: str = "disarmed by user") -> None:
        if self.arm is ArmState.DISARMED:
            return
        self.arm = ArmState.DISARMED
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
        reason: str = "STOP: sending failsafe values",
        subject: str = "STOP: failsafe",
    ) -> None:
        """Failsafe values ahead of everything queued, then disarm.

        Queued explicit writes are cancelled too (they would move servos after
        the failsafe); queued reads stay. Once all four are answered, an
        ArmChanged says "`subject` confirmed by the board" or why not.
        """
        self._wall = wall
        if self.link in _UP:
            self._queue_failsafe(subject)
            kept: deque[Outgoing] = deque()
            for out in self.sched.explicit:
                if isinstance(out.frame, SetServo | FastWrite) or out.frame is None:
                    self._resolve(out, None, FapError("cancelled by STOP"))
                else:
                    kept.append(out)
            self.sched.explicit = kept
        else:
            reason = f"{subject.split(':')[0]}: link is {self.link}, no failsafe sent"
        self.disarm(now, wall, reason)
        self._changed()

    def set_servo(self, servo: int, value: int, now: float, wall: float) -> bool:
        """Ask for servo 1-4 at `value`; False (and nothing sent) while disarmed."""
        SetServo(servo, value)  # raises ValueError on a bad servo or value
        if self.arm is not ArmState.ARMED:
            self._problem(
                wall, ErrorKind.REFUSED, f"servo {servo} = {value} not sent: console is DISARMED"
            )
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
            self.sched.polls.clear()
        if on != self.polling:
            self.polling = on
            self._next_poll = now
            self._changed()

    def read_once(self) -> None:
        """One read-back now: 0x06 for servos 1-3 and 0x04 for servo 4."""
        if not self.sched.polls:
            self._queue_poll()

    def submit(self, out: Outgoing) -> None:
        """An explicit request (bypasses arming); fails at once if the link is down."""
        if self.link is LinkState.DISCONNECTED:
            self._resolve(out, None, _link_down(self.link_detail))
            return
        self.sched.explicit.append(out)

    def fail_all(
        self,
        error: FapError,
        why: str = "link lost before {} answered",
        wall: float | None = None,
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
        pending += list(self.sched.failsafe) + list(self.sched.explicit) + list(self.sched.polls)
        self.in_flight.clear()
        self.sched.failsafe.clear()
        self.sched.explicit.clear()
        self.sched.polls.clear()
        self.sched.drop_writes()
        self._unsent.clear()
        for out in pending:
            self._resolve(out, None, error)

    @property
    def failsafe_pending(self) -> bool:
        """Failsafe frames still queued or unanswered."""
        return bool(self.sched.failsafe) or any(
            p.out.origin is Origin.FAILSAFE for p in self.in_flight
        )

    # -- the link thread ----------------------------------------------------------
    def link_up(self, now: float, wall: float) -> None:
        self._decoder = ReplyDecoder()
        self._timeouts_in_row = 0
        self._reset_matching()
        self._next_poll = now
        self._set_link(wall, LinkState.CONNECTED, "")

    def link_down(self, detail: str, now: float, wall: float) -> None:
        self._wall = wall
        armed = self.arm is ArmState.ARMED
        owe = armed or self.failsafe_pending or self._owed
        self.fail_all(_link_down(detail))
        self._decoder = ReplyDecoder()
        self._adopt.clear()
        self._probe_wanted = False
        self._owe(owe)
        self.disarm(
            now,
            wall,
            "link lost while ARMED: the failsafe goes out first when the link is back"
            if armed
            else "link lost",
        )
        # The board may have been reset behind the lost link: nothing is known of it.
        self._expected = [None] * SERVO_COUNT
        self._set_control(now, wall, Control.UNKNOWN)
        self._known_control = Control.UNKNOWN  # a new link starts with no knowledge
        if self.link is not LinkState.DISCONNECTED:
            self._count(ErrorKind.DISCONNECT)
            self._emit(Problem(wall, ErrorKind.DISCONNECT, detail))
        self._set_link(wall, LinkState.DISCONNECTED, detail)

    def service(self, now: float, wall: float) -> bytes:
        """Expire deadlines, then hand out as many frames as the window allows."""
        self._wall = wall
        self._expire(now, wall)
        share = round(self.wire.share(now), 3)
        if share != self._share:
            self._share = share
            self._changed()
        if self.link not in _UP:
            return b""
        if self._owed and not self.closing and not self.failsafe_pending and now >= self._owed_next:
            self._send_owed(now, wall)
        self._schedule_poll(now)
        # After a timeout only failsafe may go until the line is quiet: its echo
        # names servo and value, so even a late reply cannot be taken for it.
        # While the failsafe is owed nothing else goes either.
        hold = self._guarding(now) or self._owed
        out = bytearray()
        while len(self.in_flight) < self.config.window:
            o = self._next_frame(now, failsafe_only=hold)
            if o is None:
                break
            timeout = o.timeout
            if timeout is None:
                timeout = self.auto_timeout(o, ahead=len(self.in_flight))
            self.in_flight.append(_Pending(o, now, now + timeout))
            self._unsent.append(o)
            out += o.data
        return bytes(out)

    def sent(self, data: bytes, now: float, wall: float) -> None:
        self.tx_bytes += len(data)
        self.wire.add(now, len(data))
        for o in self._unsent:
            self.tx_frames += 1
            self._emit(Traffic(wall, "tx", o.data, o.frame))
        self._unsent.clear()
        self._changed()

    def received(self, data: bytes, now: float, wall: float) -> None:
        self._wall = wall
        self.rx_bytes += len(data)
        guarding = self._guarding(now)  # as the line was before these bytes
        for ev in self._decoder.feed(data):
            if isinstance(ev, Skipped):
                self._garbage(wall, ev.data)
            else:
                self.rx_frames += 1
                self._emit(Traffic(wall, "rx", ev.encode(), ev))
                self._answer(ev, now, wall, guarding)  # type: ignore[arg-type]  # a ReplyDecoder's
        self._last_rx = now
        if self._last_expiry is not None:
            self._episode_rx = True
        self._changed()

    def guard_time(self) -> float:
        """Seconds of quiet line wanted after a timeout before the next request goes out."""
        baud = self.config.baud
        frames = 2 * 5 * 10 / baud if baud > 0 else 0.0  # two of the longest reply
        late = max(self._lateness, default=0.0) * GUARD_LATE_FACTOR
        return min(MAX_GUARD, frames + GUARD_TURNAROUND + late)

    def auto_timeout(self, out: Outgoing, ahead: int = 0) -> float:
        """Seconds to wait for the reply: wire time at the baud, a few round trips, a margin."""
        baud = self.config.baud
        if baud <= 0:
            return REPLY_MARGIN
        wire = (len(out.data) + _reply_length(out.frame)) * 10 / baud
        return REPLY_MARGIN + WIRE_FACTOR * wire * (ahead + 1)

    def console_problem(self, wall: float, message: str) -> None:
        """The console's own trouble (its capture file), logged and counted as such."""
        self._problem(wall, ErrorKind.CONSOLE, message)
        self._changed()

    # -- observation --------------------------------------------------------------
    def snapshot(self, now: float, capture_path: str | None) -> Snapshot:
        servos = tuple(
            ServoView(
                name=cfg.name,
                range=cfg.range,
                failsafe=cfg.failsafe,
                commanded=self.commanded[i],
                acknowledged=self.acknowledged[i],
                readback=self.readback[i],
            )
            for i, cfg in enumerate(self.config.servos)
        )
        return Snapshot(
            seq=self.seq,
            port=self.port,
            baud=self.config.baud,
            link=self.link,
            link_detail=self.link_detail,
            control=self.control,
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
                self.probe_refusals,
            ),
            wire_share=self.wire.share(now),
            polling=self.polling,
            poll_hz=self.config.poll_hz,
            fast_write=self.fast_write,
            capture_path=capture_path,
            control_timeline=tuple(self.timeline),
            readback_stale=self.readback_stale,
        )

    # -- internals ----------------------------------------------------------------
    def _changed(self) -> None:
        self.seq += 1

    def _count(self, kind: ErrorKind, n: int = 1) -> None:
        self.errors[kind] = self.errors.get(kind, 0) + n

    def _problem(self, wall: float, kind: ErrorKind, message: str) -> None:
        self._count(kind)
        self._emit(Problem(wall, kind, message))
        self._changed()

    def _garbage(self, wall: float, data: bytes, during: _Pending | None = None) -> None:
        """Skipped bytes; they came while `during` (default: the oldest request) waited.

        With a request waiting, the run is reported when that request ends: as
        garbage if a good reply answers it, else as part of one corrupted reply.
        """
        self.garbage_bytes += len(data)
        self._emit(Traffic(wall, "rx", data, Skipped(data)))
        p = during if during is not None else (self.in_flight[0] if self.in_flight else None)
        if p is None:
            self._garbage_problem(wall, data)
            return
        room = SKIPPED_SHOWN - len(p.skipped_head)
        p.skipped += len(data)
        if room > 0:
            p.skipped_head += data[:room]
        p.garbage.append((wall, data))

    def _garbage_problem(self, wall: float, data: bytes) -> None:
        # One event per run, like every other kind; the bytes are counted apart.
        self._problem(wall, ErrorKind.GARBAGE, f"skipped {len(data)} bytes: {data.hex(' ')}")

    def _report_garbage(self, p: _Pending) -> None:
        """`p` ended with a good reply (or none is coming): its skipped runs were garbage."""
        for wall, data in p.garbage:
            self._garbage_problem(wall, data)
        p.garbage.clear()

    def _set_link(self, wall: float, state: LinkState, detail: str) -> None:
        if state is self.link and detail == self.link_detail:
            return
        self.link, self.link_detail = state, detail
        if state in (LinkState.NO_RESPONSE, LinkState.DISCONNECTED):
            self.readback_stale = True
        self._emit(LinkChanged(wall, state, detail))
        self._changed()

    def _set_control(self, now: float, wall: float, new: Control) -> None:
        if new is not Control.UNKNOWN:
            self._last_evidence = now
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
            # Control came back: adopt what the board reports instead of
            # replaying anything, so board and screen agree and nothing moves.
            self.sched.drop_writes()
            self._adopt = set(range(SERVO_COUNT))
            self.read_once()
        self._changed()

    def _owe(self, owe: bool, now: float = -math.inf, subject: str = LINK_BACK) -> None:
        if owe and not self._owed:
            self._owed, self._owed_next, self._owed_told = True, now, False
            self._owed_subject = subject

    def _send_owed(self, now: float, wall: float) -> None:
        """The owed failsafe batch: at once on a link that answers, else every OWED_RETRY."""
        self._owed_next = now + (OWED_RETRY if self.link is LinkState.NO_RESPONSE else 0.0)
        if not self._owed_told:
            self._owed_told = True
            self._emit(
                ArmChanged(
                    wall,
                    self.arm,
                    "the board may still hold the last commands: "
                    "sending the failsafe values before anything else",
                )
            )
        self._queue_failsafe(self._owed_subject)

    def _queue_failsafe(self, subject: str) -> None:
        self.sched.drop_writes()
        self.sched.failsafe.clear()
        # A newer batch replaces an unfinished one: only the newest reports.
        batch = self._failsafe_batch = _FailsafeBatch(subject)
        self.failsafe_outcome = None
        for i, value in enumerate(self.config.failsafe):
            self.commanded[i] = value
            frame = SetServo(i + 1, value)

            def done(reply: Reply | None, error: BaseException | None, i: int = i) -> None:
                self._failsafe_answered(batch, i, reply, error)

            self.sched.failsafe.append(Outgoing(Origin.FAILSAFE, frame, frame.encode(), done))

    def _failsafe_answered(
        self, batch: _FailsafeBatch, i: int, reply: Reply | None, error: BaseException | None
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
                self._owe(True, self._owed_next, AGAIN)
            owed_batch = self._owed and batch.subject == self._owed_subject
            if not (silent and owed_batch and self._owed_quiet):
                self._emit(ArmChanged(self._wall, self.arm, self.failsafe_outcome))
            self._owed_quiet = silent and owed_batch
            self._changed()

    def _queue_poll(self) -> None:
        for frame in (FastRead(), ReadIn(SERVO_COUNT - 1)):
            self.sched.polls.append(Outgoing(Origin.POLL, frame, frame.encode()))

    def _schedule_poll(self, now: float) -> None:
        hz = self.config.poll_hz
        if not self.polling or hz <= 0 or now < self._next_poll:
            return
        if self.sched.polls or any(p.out.origin is Origin.POLL for p in self.in_flight):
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

    def _guarding(self, now: float) -> bool:
        if self._guard_from is None:
            return False
        if now < max(self._guard_from, self._last_rx) + self.guard_time():
            return True
        self._guard_from = None
        return False

    def _next_frame(self, now: float, failsafe_only: bool = False) -> Outgoing | None:
        if failsafe_only:
            return self.sched.failsafe.popleft() if self.sched.failsafe else None
        armed = self.arm is ArmState.ARMED
        out = self.sched.next(self._build_write if armed else None)
        if out is None and armed:
            out = self._probe(now)
        if (
            out is not None
            and self._sync_due
            and (self._episode_rx or now - self._episode_start <= LATE_HORIZON)
            and not _is_write(out.frame)
        ):
            # Its reply could not be told from a late one: sync first (module docstring).
            if out.origin is Origin.POLL:
                self.sched.polls.appendleft(out)
            else:
                self.sched.explicit.appendleft(out)
            frame: Request = ReadIn(0) if isinstance(out.frame, FastRead) else FastRead()
            out = Outgoing(Origin.SYNC, frame, frame.encode())
        return out

    def _build_write(self, key: int) -> Outgoing | None:
        frame = write_frame(key, self.commanded)
        if frame is None:
            return None
        return Outgoing(Origin.WRITE, frame, frame.encode())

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
        busy = {
            i for p in self.in_flight if _is_write(p.out.frame) for i in _servos_of(p.out.frame)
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
                return self._probe_write(i, value)
        spacing = 1.0 / hz
        if now - self._last_probe < spacing:
            return None
        if not self._probe_wanted and now - self._last_evidence < spacing:
            return None  # an echo or a refusal told us recently
        for i in range(SERVO_COUNT):
            value = self._expected[i]
            if value is not None and i not in busy:
                self._last_probe = now
                self._probe_wanted = False
                return self._probe_write(i, value)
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

    def _probe_write(self, i: int, value: int) -> Outgoing:
        frame = SetServo(i + 1, value)
        return Outgoing(Origin.PROBE, frame, frame.encode())

    def _resend(self, out: Outgoing) -> None:
        """Queue `out` again if it went unconfirmed (never if refused) and is still the latest.

        Only while ARMED and control is not SAFETY PILOT (AUTO or UNKNOWN): the
        scheduler builds it from the commanded value at send time (latest value
        wins), one per timeout, until an echo, a change, a disarm, STOP or link loss.
        """
        if out.origin not in (Origin.WRITE, Origin.FAILSAFE) or self.arm is not ArmState.ARMED:
            return
        if self.control is Control.SAFETY_PILOT or self.link not in _UP:
            return
        frame = out.frame
        if not _is_write(frame):
            return
        values = [frame.value] if isinstance(frame, SetServo) else list(frame.values)
        for i, value in zip(_servos_of(frame), values, strict=True):
            if self.commanded[i] != value:
                continue  # changed since: the newer value is queued or on the wire already
            key = FAST if self.fast_write and i < 3 else i + 1
            wanted = write_frame(key, self.commanded)
            if wanted is not None and wanted != self._in_flight_write(key):
                self.sched.queue_write(key)

    def _unconfirmed(self, out: Outgoing) -> None:
        """A write of `out` may or may not have taken effect: its servos' values are unknown."""
        if _is_write(out.frame) and out.origin is not Origin.PROBE:
            for i in _servos_of(out.frame):
                self._expected[i] = None

    def _expire(self, now: float, wall: float) -> None:
        while self.in_flight and self.in_flight[0].deadline <= now:
            p = self.in_flight.popleft()
            if not self.in_flight:
                # Whatever part of a reply came in is stale now: start the next
                # exchange clean. (With requests still in flight it may be theirs.)
                for ev in self._decoder.flush():
                    if isinstance(ev, Skipped):  # flush() returns nothing else
                        self._garbage(wall, ev.data, p)
            ms = (p.deadline - p.sent_at) * 1000
            self._unanswered(p, wall, f" within {ms:.0f} ms")
            # Its reply may still come: hold the next request until the line is quiet.
            if self._last_expiry is None:
                self._episode_start = now
            self._guard_from = self._last_expiry = now
            self._sync_due = p.out.origin is not Origin.SYNC
            if p.skipped:
                continue  # the board answered (badly): not a silent board, no late reply
            self._expired.append((p.out.frame, now))
            self._timeouts_in_row += 1
            if self._timeouts_in_row >= NO_RESPONSE_AFTER and self.link is LinkState.CONNECTED:
                self._set_link(
                    wall,
                    LinkState.NO_RESPONSE,
                    f"the board does not answer ({self._timeouts_in_row} timeouts in a row)",
                )
                # A silent board says nothing about who drives the servos.
                self._set_control(now, wall, Control.UNKNOWN)
                if self.arm is ArmState.ARMED or self.failsafe_pending:
                    self._owe(True, now, AGAIN)
                    self.disarm(
                        now,
                        wall,
                        "NO RESPONSE while ARMED: the board does not answer; "
                        "the failsafe goes out first when it answers again",
                    )

    def _unanswered(self, p: _Pending, wall: float, within: str = "") -> None:
        """End `p` without a valid reply: none came in time (`within`), or it was lost.

        Bytes that came but made no frame make it a corrupted reply, not a timeout.
        A write may still take effect (it may have reached the board), and the
        message says so.
        """
        what = _what(p.out.frame, p.out.data)
        effect = "; the command may still take effect" if _is_write(p.out.frame) else ""
        self._unconfirmed(p.out)
        if p.skipped:
            # Its skipped runs are this one corrupted reply: reported once, here.
            p.garbage.clear()
            head, why = f"no valid answer to {what}{within}", _corruption(p)
            self._problem(wall, ErrorKind.CORRUPT_REPLY, f"{_corruption_line(p, what)}")
            error: RequestTimeout = CorruptReply(f"{head} from {self.port}: {why}{effect}")
        elif within:
            message = f"no answer to {what}{within}: no reply"
            self._problem(wall, ErrorKind.TIMEOUT, message)
            error = RequestTimeout(f"{message} from {self.port}{effect}")
        else:
            why = "its reply was lost (the board answered a later request)"
            self._problem(wall, ErrorKind.TIMEOUT, f"no answer to {what}: {why}")
            error = RequestTimeout(f"no answer to {what} from {self.port}: {why}{effect}")
        self._resolve(p.out, None, error)
        self._resend(p.out)

    def _answer(self, reply: Reply, now: float, wall: float, guarding: bool) -> None:
        """Match a decoded reply to the request it answers, if any (module docstring)."""
        flight = self.in_flight
        if isinstance(reply, ServoEcho | FastWriteEcho):
            for i, p in enumerate(flight):
                if _is_write(p.out.frame) and echo_of(p.out.frame) == reply:
                    for _ in range(i):
                        self._lost(flight.popleft(), wall)
                    self._match(flight.popleft(), reply, now, wall)
                    return
            if guarding or self._find_expired(reply) is not None:
                self._late(reply, now, wall)
                return
            if flight and (flight[0].out.frame is None or _fits(flight[0].out.frame, reply)):
                # The oldest write's echo, wrong: a board or line fault (the
                # fixed checksum cannot catch a damaged value byte).
                self._match(flight.popleft(), reply, now, wall)
                return
        elif guarding or (
            flight and flight[0].out.origin is Origin.SYNC and isinstance(reply, ErrorReply)
        ):
            # A sync is answered by its own kind of reply only: an error frame could be late.
            self._late(reply, now, wall)
            return
        elif flight and (flight[0].out.frame is None or _fits(flight[0].out.frame, reply)):
            self._match(flight.popleft(), reply, now, wall)
            return
        if self._since_expiry(now) is not None:
            self._late(reply, now, wall)
        elif not flight:
            self._problem(
                wall, ErrorKind.UNMATCHED, f"got {reply_text(reply)}, which matches no request"
            )
        else:
            self._problem(
                wall,
                ErrorKind.UNMATCHED,
                f"got {reply_text(reply)}, which does not answer "
                f"{_what(flight[0].out.frame, flight[0].out.data)}",
            )

    def _since_expiry(self, now: float) -> float | None:
        """Seconds since the last timeout, if a reply now can still be its late one."""
        if self._last_expiry is None or now - self._last_expiry > LATE_HORIZON:
            return None
        return now - self._last_expiry

    def _find_expired(self, reply: Reply) -> int | None:
        """Index of the oldest timed-out request `reply` can be the late answer to."""
        for i, (frame, _) in enumerate(self._expired):
            if isinstance(reply, ServoEcho | FastWriteEcho):
                if _is_write(frame) and echo_of(frame) == reply:
                    return i
            elif frame is None or _fits(frame, reply):
                return i
        return None

    def _late(self, reply: Reply, now: float, wall: float) -> None:
        """A reply to a request that already timed out: counted, never matched.

        How late it was (from the request it most likely answers, in order)
        lengthens the guard after later timeouts.
        """
        i = self._find_expired(reply)
        if i is not None:
            lateness: float | None = now - self._expired[i][1]
            for _ in range(i + 1):  # in order: the ones before it will not answer now
                self._expired.popleft()
        else:
            lateness = self._since_expiry(now)
        if lateness is not None:
            self._lateness.append(lateness)
            after = f" {lateness * 1000:.0f} ms after a timeout"
        else:
            after = ""
        self._problem(
            wall,
            ErrorKind.UNMATCHED,
            f"got {reply_text(reply)}{after}: a late reply, not taken as an answer",
        )

    def _lost(self, p: _Pending, wall: float) -> None:
        """`p`'s reply never came: the board has already answered a later request."""
        self._unanswered(p, wall)

    def _match(self, p: _Pending, reply: Reply, now: float, wall: float) -> None:
        """`reply` answers `p` (already taken out of the window)."""
        self._report_garbage(p)
        req = p.out.frame
        # The board answers in order: nothing sent before `p` can still answer.
        self._last_expiry = None
        self._expired.clear()
        self._sync_due = self._episode_rx = False
        self.rtt.add(now - p.sent_at)
        self._timeouts_in_row = 0
        if self.link is LinkState.NO_RESPONSE:
            self._set_link(wall, LinkState.CONNECTED, "")
        error: FapError | None = None
        if isinstance(reply, ErrorReply):
            self._board_error(p.out, reply, now, wall)
        elif isinstance(req, SetServo | FastWrite):
            if reply == echo_of(req):
                servos = [req.servo - 1] if isinstance(req, SetServo) else [0, 1, 2]
                values = [req.value] if isinstance(req, SetServo) else list(req.values)
                for i, v in zip(servos, values, strict=True):
                    self.acknowledged[i] = v
                    self._expected[i] = v
                    self._adopt.discard(i)
                self._set_control(now, wall, Control.AUTOPILOT)
            else:
                message = f"echo mismatch: {mismatch_words(req, reply)}"
                self._problem(wall, ErrorKind.ECHO_MISMATCH, message)
                self._unconfirmed(p.out)
                error = EchoMismatch(message, sent=req, received=reply)
        elif isinstance(reply, ReadInReply) and isinstance(req, ReadIn):
            self._read_back(req.index, reply.value, now)
        elif isinstance(reply, FastReadReply):
            for i, v in enumerate(reply.values):
                self._read_back(i, v, now)
        self._resolve(p.out, reply, error)

    def _board_error(self, out: Outgoing, reply: ErrorReply, now: float, wall: float) -> None:
        kind = _ERROR_KINDS.get(reply.kind, ErrorKind.UNKNOWN_CODE)
        what = _what(out.frame, out.data)
        if reply.kind is not ErrorCode.SAFETY_PILOT:
            self._problem(wall, kind, f"board answered {reply.label} to {what}")
            return
        if out.origin is Origin.PROBE and self.control is Control.SAFETY_PILOT:
            # The expected answer: it confirms the mode. Counted apart, so the
            # user's own refused commands stand out in the log and the count.
            self.probe_refusals += 1
        else:
            whose = {Origin.PROBE: "probe ", Origin.FAILSAFE: "failsafe "}.get(out.origin, "")
            self._problem(
                wall, kind, f"board refused {whose}{what}: safety pilot has control (0xFE)"
            )
        self._set_control(now, wall, Control.SAFETY_PILOT)

    def _read_back(self, i: int, value: int, now: float) -> None:
        self.readback[i] = value
        self._readback_at[i] = now
        self.readback_stale = False
        if i in self._adopt and self.control is Control.AUTOPILOT:
            self._adopt.discard(i)
            self.commanded[i] = value
            self._expected[i] = value
        elif (
            self.arm is ArmState.ARMED
            and self.control is Control.AUTOPILOT
            and self._expected[i] is not None
            and value != self._expected[i]
        ):
            # The board reports something we did not command: maybe a takeover.
            self._probe_wanted = True

    def _resolve(self, out: Outgoing, reply: Reply | None, error: BaseException | None) -> None:
        if out.done is not None:
            out.done(reply, error)
