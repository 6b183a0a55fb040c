"""`fap-console decode FILE`: a capture file as decoded frames, with timestamps, errors and gaps."""

from __future__ import annotations

import argparse
import functools
import time
from collections import Counter, deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..capture import BadLine, CaptureLines, CaptureRecord, TimeBack, is_closing
from ..client.matching import REPLY_MARGIN
from ..config import ConsoleConfig
from ..errors import CaptureError
from ..protocol import (
    ErrorReply,
    FastRead,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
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


def read_lines(path: Path) -> Iterator[CaptureRecord | BadLine | TimeBack]:
    """Every record of a capture file, or why a line is not one, or where time went back;
    a bad line does not stop it. Streamed: nothing is held but the line being read."""
    lines = CaptureLines(path, final=True)
    try:
        f = lines.open()
    except CaptureError as e:
        raise CommandFailed(str(e)) from None
    with f:
        yield from lines.read(f)


@dataclass
class Sent:
    """A request on the wire, waiting for the reply that answers it."""

    t: float
    line: int
    frame: FrameEvent
    """The request, or Skipped for bytes that make none (a deliberately bad checksum)."""
    data: bytes


def _fits(request: FrameEvent, reply: FrameEvent) -> bool:
    """Could `reply` answer `request`? (A board error answers anything, even bad bytes.)"""
    if isinstance(reply, ErrorReply):
        return True
    pairs = (
        (SetServo, ServoEcho),
        (FastWrite, FastWriteEcho),
        (ReadIn, ReadInReply),
        (FastRead, FastReadReply),
    )
    return any(isinstance(request, q) and isinstance(reply, r) for q, r in pairs)


def answered_by(pending: Iterable[Sent], reply: FrameEvent) -> Sent | None:
    """The request `reply` answers: the board answers in order, so the oldest that fits;
    an echo goes to the write it repeats if one is waiting (its value names it)."""
    if isinstance(reply, ServoEcho | FastWriteEcho):
        for sent in pending:
            if isinstance(sent.frame, SetServo | FastWrite) and _echo(sent.frame) == reply:
                return sent
    return next((sent for sent in pending if _fits(sent.frame, reply)), None)


_echo = functools.lru_cache(maxsize=1024)(echo_of)
"""The echo a write gets (frames are values: one made per distinct write, not per frame)."""


def clock_text(t: float) -> str:
    """Local time of day with milliseconds: "14:03:07.125"."""
    whole, ms = divmod(round(t * 1000), 1000)
    return f"{_time_of_day(whole)}.{ms:03d}"


@functools.lru_cache(maxsize=8)
def _time_of_day(whole: int) -> str:
    # Hundreds of frames a second share their second: the clock is read once per second.
    return time.strftime("%H:%M:%S", time.localtime(whole))


BATCH = 512
"""Lines written at once (a write and a flush per line cost more than the decoding)."""


class Decoding:
    """Turns capture lines into printed (or emitted) frames, errors, garbage and gaps."""

    def __init__(self, config: ConsoleConfig, out: Output, gap: float, where: str) -> None:
        self.config = config
        self.out = out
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
        self.frames: Counter[str] = Counter()
        self.errors: Counter[str] = Counter()
        self.garbage: Counter[str] = Counter()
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
        self._described: dict[tuple[object, object], str] = {}
        self._sizes: dict[type, int] = {}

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

    def _describe(self, event: FrameEvent, request: FrameEvent | None) -> str:
        key = (event, request)
        text = self._described.get(key)
        if text is None:
            if len(self._described) > 4096:
                self._described.clear()
            text = self._described[key] = describe(event, self.config, request)
        return text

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
        text = f"no reply to {self._words(sent.frame)} (line {sent.line})"
        if before_close:
            text += " before the capture closed"
        self.out.emit(
            {"kind": "no_reply", "t": sent.t, "line": sent.line, "request": sent.data.hex(),
             "text": text}
        )  # fmt: skip
        self._say(f"{clock_text(sent.t)}  {self._rel(sent.t)}  --  {'':<15} {text}")

    def _words(self, frame: FrameEvent) -> str:
        if isinstance(frame, Skipped):
            return f"the bad request {hexs(frame.data)}"
        return describe(frame, self.config)

    def _rel(self, t: float) -> str:
        return f"+{t - (self.start if self.start is not None else t):9.3f}"

    def _show(self, t: float, direction: str, number: int, event: FrameEvent) -> None:
        if isinstance(event, Skipped):
            size = len(event.data)
        else:
            size = self._sizes.get(type(event), 0) or self._sizes.setdefault(
                type(event),
                len(event.encode()),  # 3 or 5: one size for each kind of frame
            )
        unshown = self.unshown[direction]
        data = bytes(unshown[:size])
        del unshown[:size]
        answered: Sent | None = None
        if direction == "tx":
            self.pending.append(Sent(t, number, event, data))
        elif not isinstance(event, Skipped):
            answered = answered_by(self.pending, event)
            if answered is not None:
                # The board answers in order: whatever was sent before it got no reply.
                self._give_up(lambda sent: sent is not answered)
                self.pending.popleft()
        request = answered.frame if answered is not None else None
        text = self._describe(event, request)
        json_mode = self.out.json
        record: dict[str, Any] = {}
        if json_mode:
            record = {"t": t, "line": number, "dir": direction, "hex": data.hex()}
        if isinstance(event, Skipped):
            self.garbage[direction] += len(data)
            if json_mode:
                record.update(kind="skipped", bytes=len(data))
        elif isinstance(event, ErrorReply):
            self.frames[direction] += 1
            self.errors[event.label] += 1
            if json_mode:
                record.update(kind="error", code=event.code, error=event.label)
        else:
            self.frames[direction] += 1
            if json_mode:
                record.update(kind="frame", frame=type(event).__name__)
        suffix = ""
        if answered is not None:
            rtt = t - answered.t
            suffix = f"  (+{rtt * 1000:.1f} ms)"
            if json_mode:
                record.update(rtt_ms=round(rtt * 1000, 3), answers_line=answered.line)
            wrong = isinstance(request, SetServo | FastWrite) and _echo(request) != event
            if wrong and isinstance(event, ServoEcho | FastWriteEcho):
                record["mismatch"] = True
                suffix += f" NOT the echo of line {answered.line}"
        elif direction == "rx" and not isinstance(event, Skipped):
            self.unmatched += 1
            record["unmatched"] = True
            suffix = "  (answers no request)"
        if json_mode:
            record["text"] = text
            self.out.emit(record)
        else:
            self._say(
                f"{clock_text(t)}  {self._rel(t)}  {direction}  {hexs(data):<15} {text}{suffix}"
            )

    def _not_recorded(self, sent: Sent) -> None:
        """A request near the end of a capture that ended early: its reply may have come."""
        self.not_recorded += 1
        text = (
            f"reply not recorded: the capture ends here ({self._words(sent.frame)}, "
            f"line {sent.line})"
        )
        self.out.emit(
            {"kind": "not_recorded", "t": sent.t, "line": sent.line, "request": sent.data.hex(),
             "text": text}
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
        for item in read_lines(Path(args.file)):
            decoding.feed(item)
        decoding.finish()
    finally:
        decoding.flush_lines()  # what was decoded before a failure is shown too
    if decoding.bad:
        raise CommandFailed(
            f"{args.file}: {decoding.bad} bad capture line{'s' if decoding.bad != 1 else ''} "
            "(listed above)"
        )
    return 0
