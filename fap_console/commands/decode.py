"""`fap-console decode FILE`: a capture file as decoded frames, with timestamps, errors and gaps."""

from __future__ import annotations

import argparse
import functools
import math
import time
from collections import Counter, deque
from collections.abc import Callable, Iterable, Iterator
from itertools import count
from pathlib import Path
from typing import Any, NamedTuple

from ..capture.records import (
    BadLine,
    CaptureLines,
    CaptureRecord,
    RecordBlock,
    Said,
    TimeBack,
    expect_codes,
    is_closing,
)
from ..client.matching import REPLY_MARGIN
from ..config import ConsoleConfig
from ..errors import CaptureError
from ..protocol import (
    ErrorCode,
    ErrorReply,
    FastRead,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
    InvalidRequest,
    ReadIn,
    ReadInReply,
    ReplyDecoder,
    RequestDecoder,
    ServoEcho,
    SetServo,
    Skipped,
    echo_of,
)
from ..protocol import Event as FrameEvent
from .common import CommandFailed, Output
from .describe import describe, hexs

ENDED_EARLY = "the run was killed, the disk filled up, or it is still being written"
"""Why a capture has no closing record: the console writes one whenever it closes."""

DEFAULT_GAP = 1.0
"""Seconds of silence worth a line: ten polls missed at the default 10 Hz."""


REPLY_WINDOW = 1.0
"""Seconds after which a request is taken to have got no reply: the client never
waits that long (its timeouts are well under a second at 9600 baud)."""

GIVEN_UP = REPLY_MARGIN
"""A request still unanswered this long when the next one goes out was given up
(the client's shortest reply timeout); a reply after that is a late one."""

_NEVER = math.inf
"""When the oldest request waiting went out, when none is."""


def read_lines(path: Path) -> Iterator[RecordBlock | CaptureRecord | BadLine | TimeBack]:
    """Every record of a capture file (runs of them in blocks), or why a line is not one,
    or where time went back; a bad line does not stop it. Streamed: nothing is held but
    the block being read."""
    lines = CaptureLines(path, final=True)
    try:
        f = lines.open()
    except CaptureError as e:
        raise CommandFailed(str(e)) from None
    with f:
        yield from lines.read_blocks(f)


class Frame:
    """What a frame shows wherever it comes: it depends on its direction and bytes alone
    (a decoder makes the same event of the same bytes), so a capture's few hundred
    distinct frames are each worked out once, not once for each of a million lines."""

    __slots__ = ("answers", "asks", "data", "echo", "event", "head", "kind", "label", "wire",
                 "words")  # fmt: skip

    def __init__(self, direction: str, data: bytes, event: FrameEvent, config: ConsoleConfig):
        kind = type(event)
        self.event = event
        self.kind = kind
        self.data = data
        """The bytes as they crossed the wire (a fast read's don't-care bytes too)."""
        self.head = f"  {direction}  {hexs(data):<15} "
        """The line's direction and bytes, between the time and the words."""
        self.words = describe(event, config)
        self.asks = _ANSWER.get(kind)
        """A request: the kind of reply a healthy board sends it (a board error answers any)."""
        self.echo = echo_of(event).encode() if isinstance(event, SetServo | FastWrite) else None
        """A write: the bytes of its echo."""
        self.wire = event.encode() if isinstance(event, ServoEcho | FastWriteEcho) else None
        """An echo: its bytes, to find the write it repeats."""
        self.label = event.label if isinstance(event, ErrorReply) else None
        self.answers: dict[Frame, str] = {}
        """The reply's words as the answer to each request (`answering`)."""

    def answering(self, request: Frame, config: ConsoleConfig) -> str:
        """The reply in words as the answer to `request` (which names a read reply's servo)."""
        text = self.answers.get(request)
        if text is None:
            if len(self.answers) >= ANSWERS_KEPT:
                self.answers.clear()
            text = self.answers[request] = describe(self.event, config, request.event)
        return text


_ANSWER: dict[type, type] = {
    SetServo: ServoEcho,
    FastWrite: FastWriteEcho,
    ReadIn: ReadInReply,
    FastRead: FastReadReply,
}

_SIZE: dict[type, int] = {
    type(frame): len(frame.encode())
    for frame in (
        SetServo(1, 0), ReadIn(0), FastWrite((0, 0, 0)), FastRead(), InvalidRequest(b"\x07\0\0"),
        ServoEcho(1, 0), ReadInReply(0), FastWriteEcho((0, 0, 0)), FastReadReply((0, 0, 0)),
        ErrorReply(0),
    )
}  # fmt: skip
"""Bytes in each kind of frame (what a Skipped run holds varies: its own length)."""

_LONGEST_FRAME = max(_SIZE.values())
_WANTED_FIRST = ReplyDecoder().wanted
"""What a reply decoder holding nothing wants before it can make an event."""

FRAMES_KEPT = 4096
"""Distinct frames remembered each way: real traffic has a few hundred; a capture of
noise makes more, and memory stays flat."""

ANSWERS_KEPT = 16
"""Requests a reply's words are remembered for (a read reply names the servo read)."""


_new_tuple = tuple.__new__
"""Makes a named tuple from a tuple of its fields: its constructor (a Python function) costs
twice as much, and a request is made for every frame sent."""


class Sent(NamedTuple):
    """A request on the wire, waiting for the reply that answers it."""

    t: float
    line: int
    request: Frame
    """The request, or a Skipped run for bytes that make none (a deliberately bad checksum)."""
    expect: frozenset[ErrorCode]
    """The error answers it was sent to get (the check's bad frames): no board errors."""
    probing: bool
    """A mode probe or a failsafe frame: its 0xFE says the safety pilot has control (a
    probe refused, as the console counts it), not a board error."""


_NONE: frozenset[ErrorCode] = frozenset()


def sent_expects(extra: dict[str, Any], frames: int) -> list[frozenset[ErrorCode]]:
    """The error answers each of the `frames` a tx record's bytes make was sent to get,
    from its `expect` member (one string a frame sent, as `origin`); none for a record
    without one (a hand-made or older capture's: its error answers are the board's)."""
    expect = extra.get("expect")
    if not isinstance(expect, list) or not expect:
        return [_NONE] * frames
    if len(expect) != frames:
        if len(expect) != 1:
            return [_NONE] * frames
        expect = expect * frames  # one frame sent that decodes as more (a bad frame's bytes)
    return [expect_codes(text) for text in expect]


_PROBING = ("probe", "failsafe")
"""The origins (`Origin`'s values) of a record's frames whose 0xFE is a probe refused."""


def sent_probing(extra: dict[str, Any], frames: int) -> list[bool]:
    """Which of the `frames` a tx record's bytes make went out as a mode probe or a failsafe
    frame, from its `origin` member (one a frame sent); none for a record without one."""
    origin = extra.get("origin")
    if not isinstance(origin, list) or len(origin) not in (1, frames):
        return [False] * frames
    return [o in _PROBING for o in (origin * frames if len(origin) == 1 else origin)]


def _probing(extra: dict[str, Any]) -> bool:
    origin = extra.get("origin")
    return isinstance(origin, list) and any(o in _PROBING for o in origin)


def answered_by(pending: Iterable[Sent], reply: Frame) -> Sent | None:
    """The request `reply` answers: the board answers in order, so the oldest that fits;
    an echo goes to the write it repeats if one is waiting (its value names it)."""
    if reply.wire is not None:
        for sent in pending:
            if sent.request.echo == reply.wire:
                return sent
    kind = reply.kind
    for sent in pending:
        if kind is ErrorReply or sent.request.asks is kind:
            return sent
    return None


def clock_text(t: float) -> str:
    """Local time of day with milliseconds: "14:03:07.125"."""
    whole, ms = divmod(round(t * 1000), 1000)
    return f"{_time_of_day(whole)}.{ms:03d}"


_MILLIS = tuple(f".{ms:03d}" for ms in range(1000))
"""clock_text's milliseconds, made once."""


@functools.lru_cache(maxsize=8)
def _time_of_day(whole: int) -> str:
    # Hundreds of frames a second share their second: the clock is read once per second.
    return time.strftime("%H:%M:%S", time.localtime(whole))


BATCH = 512
"""Lines written at once (a write and a flush per line cost more than the decoding)."""


class Decoding:
    """Turns capture lines into printed (or emitted) frames, errors, garbage and gaps."""

    def __init__(
        self, config: ConsoleConfig, out: Output, gap: float, where: str, *, fast: bool = True
    ) -> None:
        self.config = config
        self.fast = fast
        """Remember each distinct frame's words, and take the common record in line
        (`feed_all`); without, every frame is worked out afresh and every item goes
        through `feed`. Both print the same (a property test holds them to it)."""
        self.out = out
        self.json = out.json
        self.gap = gap
        self.where = where
        self.decoders = {"tx": RequestDecoder(), "rx": ReplyDecoder()}
        self.unshown = {"tx": bytearray(), "rx": bytearray()}
        """Bytes fed to each decoder and not yet shown: events consume them in order,
        so a frame is shown as the bytes that crossed the wire (a fast read's three
        don't-care bytes too), not as the frame re-encoded."""
        self.pending: deque[Sent] = deque()
        self.start: float | None = None
        self.last_t: float | None = None
        self.frames = {"tx": 0, "rx": 0}
        self.errors: Counter[str] = Counter()
        """Error answers by name, but those a request was sent to get (`expected`)."""
        self.expected: Counter[str] = Counter()
        self.probe_refusals = 0
        """0xFE to a mode probe or a failsafe frame: the answer that says the safety pilot
        has control (the console's `probes refused (0xFE)`). The console counts a failsafe
        frame's, the first after a takeover it had not seen yet, as an error (`board
        refused failsafe ...`); decode cannot know what the console knew then."""
        """Error answers the check asked for (its bad frames, its probes in MANUAL)."""
        self.garbage = {"tx": 0, "rx": 0}
        """Skipped bytes each way."""
        self.gaps = 0
        self.bad = 0
        self.unanswered = 0
        self.unmatched = 0
        self.cut_off: int | None = None
        """Line number of a last line cut short (ignored, with a note)."""
        self.records = 0
        self.last_line = 0
        """Line number of the last record."""
        self.closed = False
        """The last record is a closing record: the console closed the capture itself."""
        self.run_records = 0
        """Records since the last closing record (one file may hold several runs)."""
        self.not_recorded = 0
        self.backs = 0
        """Records stamped before the record above them."""
        self.first_back: int | None = None
        self._said: list[str] = []
        self._second = -1
        self._day = ""
        """The time of day of `_second` (clock_text's, made once a second)."""
        self._frames: dict[str, dict[bytes, Frame]] = {"tx": {}, "rx": {}}
        """Each distinct frame each way, by its bytes (with `fast`)."""
        self._sent: dict[bytes, list[FrameEvent]] = {}
        """What the request decoder makes of each distinct tx line (with `fast`)."""
        self._rtts: dict[float, str] = {}
        """Each round trip's words, by its seconds (exact: the same float, the same words)."""

    def _say(self, text: str) -> None:
        said = self._said
        said.append(text)
        if len(said) >= BATCH:
            self.flush_lines()

    def flush_lines(self) -> None:
        """Write the lines said so far."""
        if self._said:
            self.out.line("\n".join(self._said))
            self._said.clear()

    def feed_all(self, items: Iterable[RecordBlock | CaptureRecord | BadLine | TimeBack]) -> None:
        """Every item of a capture in turn (a block's records one by one), as `feed` takes
        each."""
        feed = self.feed
        if not self.fast:
            for item in items:
                if isinstance(item, RecordBlock):
                    for record in item.records():
                        feed(record)
                else:
                    feed(item)
            return
        # The common record (bytes between two others, no silence before them, no request
        # to give up) is taken here as `feed` takes it, its counters kept in locals until
        # `feed` takes its turn (_show reads none of them).
        pending, gap, show, show_as = self.pending, self.gap, self._show, self._show_as
        unshown_rx, unshown_tx = self.unshown["rx"], self.unshown["tx"]
        rx, tx = self.decoders["rx"], self.decoders["tx"]
        sent = self._sent
        held = 0
        """The last bytes of unshown_rx not yet fed to rx: fewer than it wants, so fed they
        would make no event."""
        want = rx.wanted
        started = self.start is not None
        last_t = self.last_t if self.last_t is not None else 0.0
        last_line = self.last_line
        taken = 0
        """Records taken here since `feed` last took one."""
        oldest = pending[0].t if pending else _NEVER
        """When the oldest request still waiting went out."""

        def hand_over(item: CaptureRecord | BadLine | TimeBack) -> None:
            """`feed` takes `item`, after the held bytes and with the counters as they are."""
            nonlocal held, taken, want, started, last_t, last_line, oldest
            if held:
                rx.feed(bytes(unshown_rx[-held:]))  # fewer bytes than it wants: no event
                held = 0
            if taken:
                self._took(taken, last_line, last_t)
                taken = 0
            feed(item)
            want = rx.wanted
            started = self.start is not None
            last_t = self.last_t if self.last_t is not None else 0.0
            last_line = self.last_line
            oldest = pending[0].t if pending else _NEVER

        try:
            for item in items:
                block: RecordBlock | None = None
                single: CaptureRecord | None = None
                rows: Iterable[tuple[float, Said, int]]
                if type(item) is RecordBlock:
                    block = item
                    rows = zip(item.t, item.said, count(item.line))
                elif type(item) is CaptureRecord:
                    single = item
                    rows = ((item.t, (item.dir, item.data, item.extra), item.line),)
                else:
                    assert isinstance(item, BadLine | TimeBack)
                    hand_over(item)
                    continue
                for t, (direction, data, extra), number in rows:
                    if (
                        started
                        and data
                        and (direction == "rx" or not ("expect" in extra or _probing(extra)))
                        and t - last_t <= gap
                        and t - oldest <= (REPLY_WINDOW if direction == "rx" else GIVEN_UP)
                    ):
                        taken += 1
                        last_line = number
                        if t > last_t:
                            last_t = t
                        if direction == "rx":
                            unshown_rx += data
                            held += len(data)
                            if held < want:
                                continue
                            if held == len(unshown_rx):  # the decoder holds nothing else
                                chunk = bytes(unshown_rx)
                                events = rx.feed(chunk)
                                if len(events) == 1 and _SIZE.get(type(events[0])) == held:
                                    # One frame of just these bytes: shown from them, and
                                    # the decoder is as new.
                                    unshown_rx.clear()
                                    held, want = 0, _WANTED_FIRST
                                    show_as(t, "rx", number, events[0], chunk)
                                    oldest = pending[0].t if pending else _NEVER
                                    continue
                            else:
                                events = rx.feed(bytes(unshown_rx[-held:]))
                            held = 0
                            want = rx.wanted
                        else:
                            known = sent.get(data)
                            if known is not None and len(known) == 1 and not unshown_tx:
                                # The line is that one frame (or run): its bytes are the line's.
                                show_as(t, "tx", number, known[0], data)
                                oldest = pending[0].t if pending else _NEVER
                                continue
                            unshown_tx += data
                            if known is not None:
                                events = known
                            else:
                                # The request decoder holds nothing from one tx line to
                                # the next (each ends in a flush: see feed), so what a
                                # line makes of it depends on its bytes alone.
                                events = tx.feed(data)
                                events += tx.flush()
                                if len(data) <= _LONGEST_FRAME:
                                    if len(sent) >= FRAMES_KEPT:
                                        sent.clear()
                                    sent[data] = events
                        for event in events:
                            show(t, direction, number, event)
                        oldest = pending[0].t if pending else _NEVER
                    else:
                        other = block.record(number) if block is not None else single
                        assert other is not None  # one or the other
                        hand_over(other)
        finally:
            if held:
                rx.feed(bytes(unshown_rx[-held:]))
            if taken:
                self._took(taken, last_line, last_t)

    def _took(self, records: int, last_line: int, last_t: float) -> None:
        """`records` records were taken as `feed` takes them, the last on `last_line`."""
        self.records += records
        self.run_records += records
        self.last_line = last_line
        self.last_t = last_t
        self.closed = False

    def feed(self, item: CaptureRecord | BadLine | TimeBack) -> None:
        if type(item) is not CaptureRecord:  # the rare cases first, by exact type: fast
            if isinstance(item, BadLine):
                self._bad(item)
            elif isinstance(item, TimeBack):
                self._back(item)
            return
        self.records += 1
        self.last_line = item.line
        if self.start is None:
            self.start = item.t
            self._say(
                f"capture starts {time.strftime('%Y-%m-%d %H:%M:%S %Z', time.localtime(item.t))}"
            )
        if self.last_t is not None and item.t - self.last_t > self.gap:
            self._flush(self.last_t, item.line)
            self._give_up(lambda sent: True)  # after a silence no request is still awaited
            self.gaps += 1
            silence = item.t - self.last_t
            self._say(f"--- {silence:.3f} s of silence ---")
            self.out.emit({"kind": "gap", "t": self.last_t, "seconds": round(silence, 6)})
        self.last_t = item.t if self.last_t is None else max(self.last_t, item.t)
        if is_closing(item):
            self._closing(item)
            return
        self.closed = False
        self.run_records += 1
        horizon = REPLY_WINDOW if item.dir == "rx" else GIVEN_UP
        if self.pending and item.t - self.pending[0].t > horizon:
            self._give_up(lambda sent: item.t - sent.t > horizon)
        self.unshown[item.dir] += item.data
        events = self.decoders[item.dir].feed(item.data)
        if item.dir == "tx":
            # The console writes whole requests, so a tx line never ends mid-frame:
            # what is left over is a malformed request, shown now rather than later.
            events += self.decoders["tx"].flush()
            kinds = zip(
                events,
                sent_expects(item.extra, len(events)),
                sent_probing(item.extra, len(events)),
                strict=True,
            )
            for event, expect, probing in kinds:
                self._show(item.t, "tx", item.line, event, expect, probing)
            return
        for event in events:
            self._show(item.t, item.dir, item.line, event)

    def _closing(self, item: CaptureRecord) -> None:
        """The console closed the capture: what is still unanswered got no reply before it."""
        self._flush(item.t, item.line)
        self._give_up(lambda sent: True, before_close=True)
        said = item.extra.get("records")
        text = f"--- capture closed (line {item.line})"
        if isinstance(said, int) and not isinstance(said, bool) and said != self.run_records:
            text += f": it says {said} records were written, this run has {self.run_records}"
        self._say(text + " ---")
        self.out.emit({"kind": "closed", "t": item.t, "line": item.line, "records": said})
        self.closed = True
        self.run_records = 0

    def _bad(self, item: BadLine) -> None:
        if self.records == 0 and self.bad == 0 and not (item.cut_off and item.looks_like_record):
            # The very first line is no capture record: say so once, not per line.
            raise CommandFailed(
                f"{self.where}: not a capture file (line {item.number}: {item.why})"
            )
        if item.cut_off and item.looks_like_record:
            self.cut_off = item.number
            self.closed = False
            self._say(
                f"--- line {item.number}, the last, is cut off (the capture ended while "
                "writing it): ignored ---"
            )
            self.out.emit({"kind": "cut_off", "line": item.number, "error": item.why})
            return
        self.bad += 1
        reason = f"{self.where}:{item.number}: {item.why}"
        self._say(f"bad capture line {reason}")
        self.out.emit({"kind": "bad_line", "line": item.number, "error": reason})

    def _back(self, item: TimeBack) -> None:
        self.backs += 1
        if self.first_back is None:
            self.first_back = item.number
        text = (
            f"--- line {item.number} is stamped {item.seconds:.3f} s before the line above it: "
            "time goes backwards (out of order; shown at the time before it) ---"
        )
        self._say(text)
        self.out.emit(
            {"kind": "time_backwards", "line": item.number, "seconds": round(item.seconds, 6)}
        )

    def _flush(self, t: float, number: int) -> None:
        for direction, decoder in self.decoders.items():
            for event in decoder.flush():
                self._show(t, direction, number, event)

    def _give_up(self, which: Callable[[Sent], bool], before_close: bool = False) -> None:
        """Requests that will get no reply now: say so, oldest first."""
        while self.pending and which(self.pending[0]):
            self._no_reply(self.pending.popleft(), before_close)

    def _no_reply(self, sent: Sent, before_close: bool = False) -> None:
        self.unanswered += 1
        text = f"no reply to {self._words(sent.request.event)} (line {sent.line})"
        if before_close:
            text += " before the capture closed"
        self.out.emit(
            {"kind": "no_reply", "t": sent.t, "line": sent.line, "request": sent.request.data.hex(),
             "text": text}
        )  # fmt: skip
        self._say(f"{clock_text(sent.t)}  {self._rel(sent.t)}  --  {'':<15} {text}")

    def _words(self, frame: FrameEvent) -> str:
        if isinstance(frame, Skipped):
            return f"the bad request {hexs(frame.data)}"
        return describe(frame, self.config)

    def _rel(self, t: float) -> str:
        return f"+{t - (self.start if self.start is not None else t):9.3f}"

    def _show(
        self,
        t: float,
        direction: str,
        number: int,
        event: FrameEvent,
        expect: frozenset[ErrorCode] = _NONE,
        probing: bool = False,
    ) -> None:
        """Say `event`, the next frame (or skipped run) of the bytes not yet shown;
        `expect`: the error answers a request was sent to get; `probing`: a mode probe
        or a failsafe frame."""
        size = len(event.data) if isinstance(event, Skipped) else _SIZE[type(event)]
        unshown = self.unshown[direction]
        if len(unshown) == size:
            data = bytes(unshown)
            unshown.clear()
        else:
            data = bytes(unshown[:size])
            del unshown[:size]
        self._show_as(t, direction, number, event, data, expect, probing)

    def _show_as(
        self,
        t: float,
        direction: str,
        number: int,
        event: FrameEvent,
        data: bytes,
        expect: frozenset[ErrorCode] = _NONE,
        probing: bool = False,
    ) -> None:
        """Say `event`, which crossed the wire as `data`."""
        kind = type(event)
        size = len(data)
        if self.fast:
            known = self._frames[direction]
            frame = known.get(data)
            if frame is None or frame.kind is not kind:
                if len(known) >= FRAMES_KEPT:
                    known.clear()
                frame = known[data] = Frame(direction, data, event, self.config)
        else:
            frame = Frame(direction, data, event, self.config)
        pending = self.pending
        answered: Sent | None = None
        text = frame.words
        if direction == "tx":
            pending.append(_new_tuple(Sent, (t, number, frame, expect, probing)))
        elif kind is not Skipped and pending:
            # Mostly the oldest request is the one: answered_by's rule, its first step.
            oldest = pending[0].request
            if frame.wire is not None:
                answered = pending[0] if oldest.echo == frame.wire else answered_by(pending, frame)
            elif kind is ErrorReply or oldest.asks is kind:
                answered = pending[0]
            else:
                answered = answered_by(pending, frame)
            if answered is not None:
                # The board answers in order: whatever was sent before it got no reply.
                while pending[0] is not answered:
                    self._no_reply(pending.popleft())
                pending.popleft()
                text = frame.answers.get(answered.request) or frame.answering(
                    answered.request, self.config
                )
        asked = False
        """An error answer the request was sent to get: the check's, not the board's error."""
        if kind is Skipped:
            self.garbage[direction] += size
        else:
            self.frames[direction] += 1
            if frame.label is not None:
                asked = (
                    answered is not None
                    and isinstance(event, ErrorReply)
                    and event.code in answered.expect
                )
                refusal = isinstance(event, ErrorReply) and event.code == ErrorCode.SAFETY_PILOT
                if asked:
                    self.expected[frame.label] += 1
                elif refusal and answered is not None and answered.probing:
                    self.probe_refusals += 1
                else:
                    self.errors[frame.label] += 1
        suffix = ""
        mismatch = False
        if answered is not None:
            rtt = t - answered.t
            suffix = self._rtts.get(rtt, "")
            if not suffix:  # the few thousand round trips of a capture, each said once
                suffix = f"  (+{rtt * 1000:.1f} ms)"
                if self.fast:
                    if len(self._rtts) >= FRAMES_KEPT:
                        self._rtts.clear()
                    self._rtts[rtt] = suffix
            if asked:
                suffix = " (expected)" + suffix
            echo = answered.request.echo
            if echo is not None and frame.wire is not None and echo != frame.wire:
                mismatch = True
                suffix += f" NOT the echo of line {answered.line}"
        elif direction == "rx" and kind is not Skipped:
            self.unmatched += 1
            suffix = "  (answers no request)"
        if self.json:
            record: dict[str, Any] = {"t": t, "line": number, "dir": direction, "hex": data.hex()}
            if kind is Skipped:
                record.update(kind="skipped", bytes=size)
            elif isinstance(event, ErrorReply):
                record.update(kind="error", code=event.code, error=frame.label)
                if asked:
                    record["expected"] = True
            else:
                record.update(kind="frame", frame=kind.__name__)
            if answered is not None:
                rtt = t - answered.t
                record.update(rtt_ms=round(rtt * 1000, 3), answers_line=answered.line)
                if mismatch:
                    record["mismatch"] = True
            elif direction == "rx" and kind is not Skipped:
                record["unmatched"] = True
            record["text"] = text
            self.out.emit(record)
            return
        # clock_text's, with the time of day made once a second.
        whole, ms = divmod(round(t * 1000), 1000)
        if whole != self._second:
            self._second, self._day = whole, _time_of_day(whole)
        start = self.start
        # A width in an f-string costs a third more than in %-formatting (a million lines).
        rel = "%9.3f" % (t - (start if start is not None else t))  # noqa: UP031
        said = self._said
        said.append(f"{self._day}{_MILLIS[ms]}  +{rel}{frame.head}{text}{suffix}")
        if len(said) >= BATCH:
            self.flush_lines()

    def _not_recorded(self, sent: Sent) -> None:
        """A request near the end of a capture that ended early: its reply may have come."""
        self.not_recorded += 1
        text = (
            f"reply not recorded: the capture ends here ({self._words(sent.request.event)}, "
            f"line {sent.line})"
        )
        self.out.emit(
            {"kind": "not_recorded", "t": sent.t, "line": sent.line,
             "request": sent.request.data.hex(), "text": text}
        )  # fmt: skip
        self._say(f"{clock_text(sent.t)}  {self._rel(sent.t)}  --  {'':<15} {text}")

    def _ended_early(self) -> None:
        where = f"after line {self.last_line}" if self.last_line else "with no record at all"
        text = f"the capture ends early, {where}: no closing record ({ENDED_EARLY})"
        self._say(f"--- {text} ---")
        self.out.emit({"kind": "ended_early", "t": self.last_t, "line": self.last_line,
                       "text": text})  # fmt: skip

    def _cut_frames(self, t: float) -> None:
        """Bytes of a frame the capture ended in the middle of: not garbage, just cut."""
        for direction, data in self.unshown.items():
            if not data:
                continue
            text = f"the capture ends mid-frame: {hexs(bytes(data))} (the rest was not recorded)"
            self.out.emit({"kind": "cut_frame", "t": t, "line": self.last_line, "dir": direction,
                           "hex": data.hex(), "text": text})  # fmt: skip
            self._say(f"{clock_text(t)}  {self._rel(t)}  {direction}  {hexs(bytes(data)):<15} "
                          f"{text}")  # fmt: skip
            data.clear()
            self.decoders[direction] = ReplyDecoder() if direction == "rx" else RequestDecoder()

    def finish(self) -> None:
        if self.last_t is not None and not self.closed:
            self._cut_frames(self.last_t)
        if self.last_t is not None:
            self._flush(self.last_t, 0)
        if self.closed:
            self._give_up(lambda sent: True)
        else:
            # Nothing after the last recorded byte is known: not "no reply".
            while self.pending:
                self._not_recorded(self.pending.popleft())
            self._ended_early()
        duration = (self.last_t - self.start) if self.start is not None and self.last_t else 0.0
        summary = {
            "kind": "summary",
            "seconds": round(duration, 6),
            "frames": {"tx": self.frames["tx"], "rx": self.frames["rx"]},
            "errors": dict(self.errors),
            "expected": dict(self.expected),
            "probe_refusals": self.probe_refusals,
            "skipped_bytes": {"tx": self.garbage["tx"], "rx": self.garbage["rx"]},
            "gaps": self.gaps,
            "no_reply": self.unanswered,
            "unmatched_replies": self.unmatched,
            "bad_lines": self.bad,
            "cut_off_line": self.cut_off,
            "closed": self.closed,
            "not_recorded": self.not_recorded,
            "time_backwards": self.backs,
        }
        if self.bad:
            self.out.partial = summary
        else:
            self.out.result({**summary, "ok": True})
        errors = ", ".join(f"{k} x{n}" for k, n in sorted(self.errors.items())) or "none"
        if self.expected:
            errors += "; expected in the check: " + ", ".join(
                f"{k} x{n}" for k, n in sorted(self.expected.items())
            )
        if self.probe_refusals:
            errors += f"; probes refused (0xFE): {self.probe_refusals}"
        self._say(
            f"summary: {duration:.3f} s, {self.frames['tx']} frames tx, {self.frames['rx']} rx; "
            f"board errors: {errors}; no reply: {self.unanswered}; "
            f"replies to no request: {self.unmatched}; skipped bytes: tx {self.garbage['tx']}, "
            f"rx {self.garbage['rx']}; gaps over {self.gap:g} s: {self.gaps}; "
            f"bad lines: {self.bad}"
            + (
                f"; TIME GOES BACKWARDS {self.backs}x (first at line {self.first_back})"
                if self.backs
                else ""
            )
            + ("" if self.closed else f"; ENDED EARLY, replies not recorded: {self.not_recorded}")
        )


def run(args: argparse.Namespace, config: ConsoleConfig, out: Output) -> int:
    decoding = Decoding(config, out, args.gap, args.file)
    try:
        decoding.feed_all(read_lines(Path(args.file)))
        decoding.finish()
    finally:
        decoding.flush_lines()  # what was decoded before a failure is shown too
    if decoding.bad:
        raise CommandFailed(
            f"{args.file}: {decoding.bad} bad capture line{'s' if decoding.bad != 1 else ''} "
            "(listed above)"
        )
    return 0
