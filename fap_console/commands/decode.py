"""`fap-console decode FILE`: a capture file as decoded frames, with timestamps, errors and gaps."""

from __future__ import annotations

import argparse
import math
import time
from collections import Counter, deque
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..capture import CaptureRecord, parse_record
from ..config import ConsoleConfig
from ..errors import CaptureError
from ..protocol import ErrorReply, ReplyDecoder, RequestDecoder, Skipped
from ..protocol import Event as FrameEvent
from .common import CommandFailed, Output
from .describe import describe, hexs

DEFAULT_GAP = 1.0
"""Seconds of silence worth a line: ten polls missed at the default 10 Hz."""


@dataclass(frozen=True)
class BadLine:
    number: int
    reason: str
    """One line naming the file and line number (from the capture module)."""


def read_lines(path: Path) -> Iterator[CaptureRecord | BadLine]:
    """Every record of a capture file, or why a line is not one; a bad line does not stop it."""
    where = str(path)
    try:
        handle = path.open("rb")
    except FileNotFoundError:
        raise CommandFailed(f"no such capture file: {where}") from None
    except IsADirectoryError:
        raise CommandFailed(f"{where} is a directory, not a capture file") from None
    except OSError as e:
        raise CommandFailed(f"cannot read capture file {where}: {e.strerror or e}") from None
    with handle:
        for number, raw in enumerate(handle, start=1):
            if not raw.strip():
                continue
            try:
                record = parse_record(raw.decode("utf-8"), number, where)
            except UnicodeDecodeError:
                yield BadLine(number, f"{where}:{number}: not UTF-8 text")
                continue
            except CaptureError as e:
                reason = str(e)
                if not raw.endswith(b"\n"):
                    reason += " (the last line, cut off: a killed run?)"
                yield BadLine(number, reason)
                continue
            if not math.isfinite(record.t):
                yield BadLine(number, f'{where}:{number}: "t" must be a finite number')
                continue
            yield record


def clock_text(t: float) -> str:
    """Local time of day with milliseconds: "14:03:07.125"."""
    whole, ms = divmod(round(t * 1000), 1000)
    return time.strftime("%H:%M:%S", time.localtime(whole)) + f".{ms:03d}"


class Decoding:
    """Turns capture lines into printed (or emitted) frames, errors, garbage and gaps."""

    def __init__(self, config: ConsoleConfig, out: Output, gap: float) -> None:
        self.config = config
        self.out = out
        self.gap = gap
        self.decoders = {"tx": RequestDecoder(), "rx": ReplyDecoder()}
        self.unshown = {"tx": bytearray(), "rx": bytearray()}
        """Bytes fed to each decoder and not yet shown: events consume them in order,
        so a frame is shown as the bytes that crossed the wire (a fast read's three
        don't-care bytes too), not as the frame re-encoded."""
        self.pending: deque[tuple[float, FrameEvent]] = deque(maxlen=64)
        self.start: float | None = None
        self.last_t: float | None = None
        self.frames: Counter[str] = Counter()
        self.errors: Counter[str] = Counter()
        self.garbage: Counter[str] = Counter()
        self.gaps = 0
        self.bad = 0

    def feed(self, item: CaptureRecord | BadLine) -> None:
        if isinstance(item, BadLine):
            self.bad += 1
            self.out.line(f"bad capture line {item.reason}")
            self.out.emit({"kind": "bad_line", "line": item.number, "error": item.reason})
            return
        if self.start is None:
            self.start = item.t
            self.out.line(
                f"capture starts {time.strftime('%Y-%m-%d %H:%M:%S %Z', time.localtime(item.t))}"
            )
        if self.last_t is not None and item.t - self.last_t > self.gap:
            self._flush(self.last_t, item.line)
            self.gaps += 1
            self.pending.clear()  # after a silence no earlier request is still awaited
            silence = item.t - self.last_t
            self.out.line(f"--- {silence:.3f} s of silence ---")
            self.out.emit({"kind": "gap", "t": self.last_t, "seconds": round(silence, 6)})
        self.last_t = item.t if self.last_t is None else max(self.last_t, item.t)
        self.unshown[item.dir] += item.data
        events = self.decoders[item.dir].feed(item.data)
        if item.dir == "tx":
            # The console writes whole requests, so a tx line never ends mid-frame:
            # what is left over is a malformed request, shown now rather than later.
            events += self.decoders["tx"].flush()
        for event in events:
            self._show(item.t, item.dir, item.line, event)

    def _flush(self, t: float, number: int) -> None:
        for direction, decoder in self.decoders.items():
            for event in decoder.flush():
                self._show(t, direction, number, event)

    def _show(self, t: float, direction: str, number: int, event: FrameEvent) -> None:
        request: object = None
        rtt: float | None = None
        if direction == "tx":
            self.pending.append((t, event))
        elif not isinstance(event, Skipped) and self.pending:
            sent_at, request = self.pending.popleft()
            rtt = t - sent_at
        size = len(event.data if isinstance(event, Skipped) else event.encode())
        data = bytes(self.unshown[direction][:size])
        del self.unshown[direction][:size]
        text = describe(event, self.config, request)
        record: dict[str, Any] = {"t": t, "line": number, "dir": direction, "hex": data.hex()}
        if isinstance(event, Skipped):
            self.garbage[direction] += len(data)
            record.update(kind="skipped", bytes=len(data))
        elif isinstance(event, ErrorReply):
            self.frames[direction] += 1
            self.errors[event.label] += 1
            record.update(kind="error", code=event.code, error=event.label)
        else:
            self.frames[direction] += 1
            record.update(kind="frame", frame=type(event).__name__)
        record["text"] = text
        if rtt is not None:
            record["rtt_ms"] = round(rtt * 1000, 3)
        self.out.emit(record)
        rel = t - (self.start if self.start is not None else t)
        suffix = f"  (+{rtt * 1000:.1f} ms)" if rtt is not None else ""
        self.out.line(f"{clock_text(t)}  +{rel:9.3f}  {direction}  {hexs(data):<15} {text}{suffix}")

    def finish(self) -> None:
        if self.last_t is not None:
            self._flush(self.last_t, 0)
        duration = (self.last_t - self.start) if self.start is not None and self.last_t else 0.0
        summary = {
            "kind": "summary",
            "seconds": round(duration, 6),
            "frames": {"tx": self.frames["tx"], "rx": self.frames["rx"]},
            "errors": dict(self.errors),
            "skipped_bytes": {"tx": self.garbage["tx"], "rx": self.garbage["rx"]},
            "gaps": self.gaps,
            "bad_lines": self.bad,
        }
        if self.bad:
            self.out.partial = summary
        else:
            self.out.result({**summary, "ok": True})
        errors = ", ".join(f"{k} x{n}" for k, n in sorted(self.errors.items())) or "none"
        self.out.line(
            f"summary: {duration:.3f} s, {self.frames['tx']} frames tx, {self.frames['rx']} rx; "
            f"board errors: {errors}; skipped bytes: tx {self.garbage['tx']}, "
            f"rx {self.garbage['rx']}; gaps over {self.gap:g} s: {self.gaps}; "
            f"bad lines: {self.bad}"
        )


def run(args: argparse.Namespace, config: ConsoleConfig, out: Output) -> int:
    decoding = Decoding(config, out, args.gap)
    for item in read_lines(Path(args.file)):
        decoding.feed(item)
    decoding.finish()
    if decoding.bad:
        raise CommandFailed(
            f"{args.file}: {decoding.bad} bad capture line{'s' if decoding.bad != 1 else ''} "
            "(listed above)"
        )
    return 0
