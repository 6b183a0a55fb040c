"""Opening a capture for replay, plot or a summary: its first record and its last line.

Nothing here reads the whole file: the readers stream it (`capture.CaptureLines`) from
the offsets they keep. A capture still being written ends in a line cut short; the
readers leave it until its newline arrives. A file that ended early (killed, disk
full) just has no closing record.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..capture.records import (
    SUMMARY_KEY,
    BadLine,
    CaptureLines,
    CaptureRecord,
    TimeBack,
    is_closing,
    record_of,
)
from ..errors import CaptureError, FapError

HEAD_LINES = 1000
"""Lines read for a first record before a file is taken for no capture at all."""
TAIL_BYTES = 1 << 16
"""Bytes read from a file's end for its closing record (a record is well under this)."""


class NotACapture(FapError):
    """The file cannot be read, or holds nothing that is a capture record.

    `unreadable`: the file could not be read at all (the message says why); False when
    it holds no record (the message names its first bad line) or is a directory.
    """

    def __init__(self, message: str, *, unreadable: bool) -> None:
        super().__init__(message)
        self.unreadable = unreadable


@dataclass
class CaptureSource:
    """A capture file: where it is, its first record, and how big it was when opened."""

    path: Path
    first: CaptureRecord | None
    """The first record (None: the file holds none yet)."""
    size: int
    mtime: float
    head_bad: list[BadLine] = field(default_factory=list)
    """Bad lines before the first record."""

    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> CaptureSource:
        """Open `path` and read up to its first record; NotACapture (one line) if it is
        no capture file."""
        where = str(path)
        p = Path(path)
        lines = CaptureLines(p, final=False)
        try:
            f = lines.open()
        except CaptureError as e:
            # A directory was read as far as it goes: it is no capture file.
            raise NotACapture(str(e), unreadable=not p.is_dir()) from None
        with f:
            stat = os.fstat(f.fileno())
            first: CaptureRecord | None = None
            bad: list[BadLine] = []
            for item in lines.read(f):
                if isinstance(item, CaptureRecord):
                    first = item
                    break
                if isinstance(item, BadLine):
                    bad.append(item)
                if lines.line >= HEAD_LINES:
                    break
            if first is None and not bad:
                # A last line with no newline is left unread above: read it as final.
                rest = CaptureLines(p, lines.offset, lines.line, final=True)
                for item in rest.read(f):
                    if isinstance(item, BadLine) and not (item.cut_off and item.looks_like_record):
                        bad.append(item)
        if first is None and bad:
            head = bad[0]
            why = f"{where} is not a capture file (line {head.number}: {head.why})"
            raise NotACapture(why, unreadable=False)
        return cls(p, first, stat.st_size, stat.st_mtime, bad)

    @property
    def start(self) -> float:
        return self.first.t if self.first is not None else 0.0

    def lines(
        self, offset: int = 0, line: int = 0, last_t: float = float("-inf"), final: bool = False
    ) -> CaptureLines:
        return CaptureLines(self.path, offset, line, last_t, final=final)

    def changed(self) -> bool:
        """Has the file changed (grown, been rewritten) since it was opened?"""
        try:
            stat = self.path.stat()
        except OSError:
            return True
        return (stat.st_size, stat.st_mtime) != (self.size, self.mtime)


def closing_record(path: Path, size: int | None = None) -> CaptureRecord | None:
    """The file's last line if it is a closing record (read from the end only)."""
    try:
        with path.open("rb") as f:
            end = f.seek(0, os.SEEK_END) if size is None else size
            start = max(0, end - TAIL_BYTES)
            f.seek(start)
            tail = f.read(end - start)
    except OSError:
        return None
    if not tail.endswith(b"\n"):
        return None
    lines = tail[:-1].rsplit(b"\n", 1)
    if len(lines) == 1 and start > 0:
        return None  # the last line is longer than the tail read: no record
    try:
        record = record_of(lines[-1])
    except CaptureError:
        return None
    return record if is_closing(record) else None


def closing_summary(record: CaptureRecord | None) -> dict[str, Any] | None:
    """The summary a closing record carries, if it is one."""
    if record is None:
        return None
    summary = record.extra.get(SUMMARY_KEY)
    return summary if isinstance(summary, dict) else None


__all__ = [
    "BadLine",
    "CaptureSource",
    "NotACapture",
    "TimeBack",
    "closing_record",
    "closing_summary",
]
