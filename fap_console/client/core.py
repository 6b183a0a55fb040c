"""`ClientCore`: the board client's logic, sans-I/O: intents and bytes in, bytes and events out.

No port, thread or clock here: every call gets `now` (monotonic seconds, for
deadlines, round trips and rates) and `wall` (unix seconds, for event stamps),
so the same core runs on the link thread or on virtual time in a test.

One object, one import (`from fap_console.client import ClientCore`); each rule
has one home, mixed in here:
- matching.py: replies matched to requests, timeouts, the quiet guard, late
  replies (a `Matcher` that returns outcomes; this module acts on them);
- safety.py: arming, STOP, failsafe batches, the owed failsafe, the transitions;
- control.py: who has control (AUTO / SAFETY PILOT), probes, adopted read-backs;
- writes.py: latest-value-wins writes, re-sends, polls, the next frame;
- messages.py: every sentence.
"""

from __future__ import annotations

from ..errors import CorruptReply, EchoMismatch, FapError, LossKind, RequestTimeout
from ..events import Problem, Traffic
from ..protocol import (
    SERVO_COUNT,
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
from ..scheduler import Origin, Outgoing
from ..state import ArmState, Control, Counters, ErrorKind, LinkState, ServoView, Snapshot
from . import messages, safety
from .base import UP
from .boot import BootRules
from .control import ControlRules
from .matching import Late, Matched, Pending, is_write
from .messages import Corruption
from .safety import Safety, Trigger, step
from .writes import Writes


class ClientCore(Safety, ControlRules, Writes, BootRules):
    """State and decisions of one board client; see the module docstring."""

    # -- the link thread ----------------------------------------------------------
    def link_up(self, now: float, wall: float) -> None:
        self._decoder = ReplyDecoder()
        self._timeouts_in_row = 0
        self.matcher.reset()
        self._next_poll = now
        self._boot_start(now, wall)  # CONNECTED, or CONNECTING until the board answers

    def link_down(
        self, detail: str, now: float, wall: float, kind: LossKind = LossKind.LOST
    ) -> None:
        """The link is down; `kind` says why (LOST: `detail` is the link's own sentence)."""
        self._wall = wall
        self._loss = kind
        self.boot.ended()
        armed = self.arm is ArmState.ARMED
        owe = step(self.arm, Trigger.LINK_LOST).owes or self.failsafe_pending or self._owed
        self.fail_all(self._link_down_error(detail))
        self._decoder = ReplyDecoder()
        self._adopt.clear()
        self._probe_wanted = False
        self._owe(owe)
        self.disarm(now, wall, messages.LINK_LOST_ARMED if armed else messages.LINK_LOST)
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
        booting = self._boot_waiting(now, wall)
        if self.link not in UP and not booting:
            return b""
        if not booting:
            if self._owed_due(now):
                self._send_owed(now, wall)
            self._schedule_poll(now)
        # After a timeout only failsafe may go until the line is quiet: its echo
        # names servo and value, so even a late reply cannot be taken for it.
        # While the failsafe is owed, or the board has not answered since the
        # port opened, nothing else goes either.
        hold = self.matcher.guarding(now) or self._owed or booting
        out = bytearray()
        while len(self.in_flight) < self.config.window:
            o = self._next_frame(now, failsafe_only=hold)
            if o is None and booting:
                o = self._boot_probe(now)
            if o is None:
                break
            self.matcher.send(o, now)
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
        guarding = self.matcher.guarding(now)  # as the line was before these bytes
        for ev in self._decoder.feed(data):
            if isinstance(ev, Skipped):
                self._garbage(wall, ev.data)
            else:
                self.rx_frames += 1
                self._emit(Traffic(wall, "rx", ev.encode(), ev))
                self._answer(ev, now, wall, guarding)  # type: ignore[arg-type]  # a ReplyDecoder's
        self.matcher.received(now)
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

    def _expire(self, now: float, wall: float) -> None:
        while (p := self.matcher.expired(now)) is not None:
            if not self.in_flight:
                # Whatever part of a reply came in is stale now: start the next
                # exchange clean. (With requests still in flight it may be theirs.)
                for ev in self._decoder.flush():
                    if isinstance(ev, Skipped):  # flush() returns nothing else
                        self._garbage(wall, ev.data, p)
            ms = (p.deadline - p.sent_at) * 1000
            self._unanswered(p, wall, f" within {ms:.0f} ms")
            # Its reply may still come: hold the next request until the line is quiet.
            if not self.matcher.timed_out(p, now):
                continue
            if p.out.origin is Origin.BOOT:
                self._boot_unanswered(wall)  # expected while it boots: not a timeout in a row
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
                self._set_control(now, wall, Control.UNKNOWN)
                if step(self.arm, Trigger.NO_RESPONSE).owes or self.failsafe_pending:
                    self._owe(True, now, messages.AGAIN)
                    self.disarm(now, wall, messages.NO_RESPONSE_ARMED)

    def _unanswered(self, p: Pending, wall: float, within: str = "") -> None:
        """End `p` without a valid reply: none came in time (`within`), or it was lost.

        Bytes that came but made no frame make it a corrupted reply, not a timeout.
        A write may still take effect (it may have reached the board), and the
        message says so.
        """
        asked = messages.what(p.out.frame, p.out.data)
        effect = "; the command may still take effect" if is_write(p.out.frame) else ""
        self._unconfirmed(p.out)
        if p.out.origin is Origin.BOOT and not p.skipped:
            self._resolve(p.out, None, RequestTimeout(f"no answer to {asked}"))
            return  # the boot wait's own read: expected to go unanswered for a while
        effect += self._boot_hint()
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
        self._resend(p.out)

    def _answer(self, reply: Reply, now: float, wall: float, guarding: bool) -> None:
        """Act on what matching says `reply` is."""
        outcome = self.matcher.match(reply, now, guarding)
        if isinstance(outcome, Matched):
            for lost in outcome.lost:  # the board already answered a later request
                self._unanswered(lost, wall)
            self._match(outcome.pending, reply, now, wall)
        elif isinstance(outcome, Late):
            self._problem(wall, ErrorKind.UNMATCHED, messages.late(reply, outcome.lateness))
        else:
            oldest = outcome.oldest
            asked = None if oldest is None else messages.what(oldest.out.frame, oldest.out.data)
            self._problem(wall, ErrorKind.UNMATCHED, messages.unmatched(reply, asked))

    def _match(self, p: Pending, reply: Reply, now: float, wall: float) -> None:
        """`reply` answers `p` (already taken out of the window)."""
        self._report_garbage(p)
        req = p.out.frame
        self.rtt.add(now - p.sent_at)
        self._timeouts_in_row = 0
        # The board's first answer since the port opened ends the boot wait (CONNECTED).
        if not self._heard(p, reply, now, wall) and self.link is LinkState.NO_RESPONSE:
            self._set_link(wall, LinkState.CONNECTED, "")
        error: FapError | None = None
        if isinstance(reply, ErrorReply):
            self._board_error(p.out, reply, now, wall)
        elif isinstance(req, SetServo | FastWrite):
            if reply == echo_of(req):
                self._echoed(req, now, wall)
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
