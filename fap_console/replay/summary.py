"""One capture in a line: when, which port, how long, frames, errors, times armed, and
what is wrong with the file.

A cleanly closed capture says all that in its closing record (`capture.Tally`), so its
summary costs two short reads: the first record and the last line. A file without
one (killed, still being written, or changed since) is played through the client's
logic once, like a replay, and what that found is cached in the state directory,
keyed by the file's path, size and modification time.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import re
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from ..capture.records import MAX_T, state_dir
from ..config import ConsoleConfig
from .index import Index, Indexer
from .source import CaptureSource, NotACapture, closing_record, closing_summary

_NAME = re.compile(r"^\d{8}-\d{6}-\d+-(?P<port>.+)-\d+$")
"""The default capture name: STAMP-PORTSLUG-PID (capture.default_capture_path)."""

VERSION = 2
"""Of the cached summaries' layout and the rules that made them (2: what follows a closing
record is read too, so a summary cached by 1 may call a broken file clean)."""


@dataclass(frozen=True)
class Summary:
    path: Path
    start: float | None
    """Unix time of the first record; None for an empty or unreadable file."""
    port: str
    seconds: float
    frames: int
    errors: int
    """Errors on the wire and link losses (not the console's refusals, not a clean close)."""
    armed: int
    """Times the console was armed."""
    closed: bool
    """The file ends with its closing record (False: killed, full disk, still written)."""
    problem: str | None = None
    """Why the file is listed but holds no session: "empty", "not a capture file"."""
    bad_lines: int = 0
    """Lines that are no capture record (a file changed by hand, or broken)."""
    first_bad: int | None = None
    backs: int = 0
    """Records stamped earlier than the record above them (time running backwards)."""
    first_back: int | None = None

    def as_json(self) -> dict[str, object]:
        return {
            "path": str(self.path),
            "start": self.start,
            "port": self.port,
            "seconds": round(self.seconds, 3),
            "frames": self.frames,
            "errors": self.errors,
            "armed": self.armed,
            "closed": self.closed,
            "problem": self.problem,
            "bad_lines": self.bad_lines,
            "first_bad_line": self.first_bad,
            "time_backwards": self.backs,
            "first_time_backwards_line": self.first_back,
        }

    def flaws(self) -> list[str]:
        """What is wrong with the file, in a few words each (empty when nothing is)."""
        out = []
        if self.bad_lines:
            s = "s" if self.bad_lines != 1 else ""
            out.append(f"{self.bad_lines} bad line{s}, the first line {self.first_bad}")
        if self.backs:
            out.append(f"time goes backwards at line {self.first_back}")
        return out


def port_from_name(path: Path) -> str:
    """The port as the file name keeps it (slugged), for captures with no link note."""
    match = _NAME.match(path.stem)
    return match.group("port") if match else "?"


def _count(value: object) -> int | None:
    return value if isinstance(value, int) and not isinstance(value, bool) and value >= 0 else None


def _time(value: object) -> float | None:
    if isinstance(value, int | float) and not isinstance(value, bool) and 0 <= value <= MAX_T:
        return float(value)
    return None


def from_closing(path: Path, source: CaptureSource) -> Summary | None:
    """The summary the closing record carries, if it is whole and the file is as its
    writer left it (the same first record and byte count); else None."""
    record = closing_record(path, source.size)
    given = closing_summary(record)
    if record is None or given is None or source.first is None or source.head_bad:
        return None
    start, end = _time(given.get("start")), _time(given.get("end"))
    frames, errors, armed = given.get("frames"), given.get("errors"), given.get("armed")
    port, size = given.get("port"), _count(given.get("bytes"))
    if start is None or end is None or not isinstance(port, str) or size is None:
        return None
    if not (isinstance(frames, Mapping) and isinstance(errors, Mapping)):
        return None
    if not isinstance(armed, Mapping):
        return None
    tx, rx, times = _count(frames.get("tx")), _count(frames.get("rx")), _count(armed.get("times"))
    counts = [_count(n) for n in errors.values()]
    if tx is None or rx is None or times is None or any(n is None for n in counts):
        return None
    closing_size = len(record_line(path, source.size))
    if start != source.first.t or size + closing_size != source.size or end < start:
        return None  # another run before this one, or the file was changed since
    return Summary(
        path,
        start,
        port.split("?", 1)[0] or port_from_name(path),
        end - start,
        tx + rx,
        sum(n for n in counts if n is not None),
        times,
        True,
    )


def record_line(path: Path, size: int) -> bytes:
    """The file's last line (with its newline)."""
    with path.open("rb") as f:
        f.seek(max(0, size - (1 << 16)))
        tail = f.read(size - max(0, size - (1 << 16)))
    return tail[tail.rstrip(b"\n").rfind(b"\n") + 1 :]


def summarize(path: Path, config: ConsoleConfig | None = None) -> Summary:
    """The file's summary: from its closing record, its cache, or one replay of it;
    never raises for a bad file."""
    try:
        source = CaptureSource.open(path)
    except NotACapture as e:
        why = str(e) if e.unreadable else "not a capture file"
        return Summary(path, None, port_from_name(path), 0.0, 0, 0, 0, False, why)
    if source.first is None:
        problem = "empty" if source.size == 0 or not source.head_bad else "no records"
        return Summary(path, None, port_from_name(path), 0.0, 0, 0, 0, False, problem)
    quick = from_closing(path, source)
    if quick is not None:
        return quick
    cached = _load(source)
    if cached is not None:
        return cached
    summary = scan_file(path, config, source).summary()
    _save(source, summary)
    return summary


@dataclass
class Scan:
    """One replay of a capture for its summary (no checkpoints kept)."""

    path: Path
    source: CaptureSource
    index: Index

    def summary(self) -> Summary:
        index, source = self.index, self.source
        bad = sum(index.bad.values()) + len(source.head_bad)
        first_bad = source.head_bad[0].number if source.head_bad else index.first_bad
        return Summary(
            self.path,
            source.start,
            index.port.split("?", 1)[0] or port_from_name(self.path),
            max(index.end - source.start, 0.0),
            index.tx_frames + index.rx_frames,
            index.errors,
            index.armed,
            index.closed,
            None,
            bad,
            first_bad,
            index.backs,
            index.first_back,
        )

    def closing_summary(self) -> dict[str, Any]:
        """What a writer's closing record would say of this capture (for tests, benches)."""
        s = self.summary()
        return {
            "start": s.start,
            "end": self.index.end,
            "port": self.index.port,
            "link_losses": self.index.error_kinds.get("DISCONNECT", 0),
            "armed": {"times": s.armed, "seconds": 0.0},
            "bytes": self.index.offset,
            "frames": {"tx": self.index.tx_frames, "rx": self.index.rx_frames},
            "errors": dict(self.index.error_kinds),
        }


def scan_file(
    path: Path, config: ConsoleConfig | None = None, source: CaptureSource | None = None
) -> Scan:
    """Play `path` through the client's logic once (streamed, flat memory)."""
    source = source or CaptureSource.open(path)
    indexer = Indexer(source, config or ConsoleConfig(), checkpoints=False, whole_file=True)
    index = indexer.run(final=True)
    if indexer.failure is not None:
        raise indexer.failure  # a bug, not the file's fault: the command says so as one
    return Scan(path, source, index)


def _cache_path(path: Path) -> Path:
    key = hashlib.sha256(os.fsencode(path.resolve())).hexdigest()[:32]
    return state_dir() / "summaries" / f"{key}.json"


def _load(source: CaptureSource) -> Summary | None:
    try:
        obj = json.loads(_cache_path(source.path).read_text(encoding="utf-8"))
        if obj.get("key") != [VERSION, os.fspath(source.path.resolve()), source.size, source.mtime]:
            return None
        fields = obj["summary"]
        fields["path"] = source.path
        summary = Summary(**fields)
    except (OSError, ValueError, TypeError, KeyError, AttributeError):
        return None
    ok = summary.start is None or math.isfinite(summary.start)
    return summary if ok else None


def _save(source: CaptureSource, summary: Summary) -> None:
    """Cache a scan's summary; a state directory that cannot be written is no error."""
    fields = asdict(summary)
    fields.pop("path")
    key = [VERSION, os.fspath(source.path.resolve()), source.size, source.mtime]
    where = _cache_path(source.path)
    with contextlib.suppress(OSError):
        where.parent.mkdir(parents=True, exist_ok=True)
        part = where.with_suffix(f".{os.getpid()}.part")
        part.write_text(json.dumps({"key": key, "summary": fields}), encoding="utf-8")
        os.replace(part, where)
