"""Reading a capture as it grows: whole lines only, a bad line skipped and counted.

A capture still being written ends in a line cut short; it is kept back until its
newline arrives. A file that ended early (killed, disk full) just has no closing
record, and a last line cut short stays unread.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path

from ..capture import CaptureRecord, is_closing, parse_record
from ..errors import CaptureError, FapError


class NotACapture(FapError):
    """The file cannot be read, or holds nothing that is a capture record."""


@dataclass
class CaptureSource:
    """A capture file read from where the last `poll` stopped."""

    path: Path
    records: list[CaptureRecord] = field(default_factory=list)
    bad_lines: int = 0
    closed: bool = False
    """The closing record was read: the session ended cleanly and nothing more comes."""
    _offset: int = 0
    _line: int = 0
    _tail: bytes = b""

    @classmethod
    def open(cls, path: str | os.PathLike[str]) -> CaptureSource:
        """Read what the file holds now; NotACapture (one line) if it is not a capture."""
        source = cls(Path(path))
        where = str(path)
        if not source.path.exists():
            raise NotACapture(f"no such capture file: {where}")
        if source.path.is_dir():
            raise NotACapture(f"{where} is a directory, not a capture file")
        source.poll()
        if not source.records and source.bad_lines:
            raise NotACapture(f"{where} is not a capture file (no line is a capture record)")
        return source

    def poll(self) -> list[CaptureRecord]:
        """The records appended since the last call (none once the file is closed)."""
        if self.closed:
            return []
        try:
            with self.path.open("rb") as f:
                f.seek(self._offset)
                chunk = f.read()
        except OSError as e:
            raise NotACapture(f"cannot read capture file {self.path}: {e.strerror or e}") from None
        self._offset += len(chunk)
        data = self._tail + chunk
        lines = data.split(b"\n")
        self._tail = lines.pop()  # b"" after a newline, else a line still being written
        new: list[CaptureRecord] = []
        for raw in lines:
            self._line += 1
            if not raw.strip():
                continue
            try:
                record = parse_record(raw.decode("utf-8"), self._line, str(self.path))
            except (CaptureError, UnicodeDecodeError):
                self.bad_lines += 1
                continue
            if not math.isfinite(record.t):
                self.bad_lines += 1
                continue
            if is_closing(record):
                self.closed = True
                break
            new.append(record)
        self.records.extend(new)
        return new
