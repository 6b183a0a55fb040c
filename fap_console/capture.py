"""Capture files: every byte each way, one JSON object per line, and a reader for them.

A line is `{"t": <unix seconds>, "dir": "tx"|"rx", "hex": "003aaa"}` plus any
extra keys. The writer flushes each line as it is written, so a crash or a
`kill -9` loses at most the line being written; a lazy writer (the client's)
creates the file with its first line, so a run that never talked to a board
(a bad port) leaves no empty file behind. The reader reports a bad line by
file and line number.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import threading
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import IO, Any, Literal

from .errors import CaptureError

Direction = Literal["tx", "rx"]


@dataclass(frozen=True)
class CaptureRecord:
    """One line of a capture: bytes that crossed the wire in one direction."""

    t: float
    """Wall-clock time (unix seconds) the bytes were written or read."""
    dir: Direction
    data: bytes
    line: int = 0
    """Line number in the file (1-based; 0 when not read from a file)."""
    extra: dict[str, Any] = field(default_factory=dict)
    """Any other keys on the line."""


def state_dir() -> Path:
    """The user's state directory for fap-console: $XDG_STATE_HOME or ~/.local/state."""
    base = os.environ.get("XDG_STATE_HOME") or ""
    root = Path(base) if os.path.isabs(base) else Path.home() / ".local" / "state"
    return root / "fap-console"


def captures_dir() -> Path:
    """Where captures go when no file is named."""
    return state_dir() / "captures"


def default_capture_path(port: str, when: float) -> Path:
    """A new capture file name: time, port and process id, so runs never collide."""
    stamp = datetime.fromtimestamp(when).strftime("%Y%m%d-%H%M%S-%f")
    slug = re.sub(r"[^A-Za-z0-9]+", "-", port).strip("-")[:40] or "port"
    return captures_dir() / f"{stamp}-{slug}-{os.getpid()}.jsonl"


def encode_record(t: float, direction: Direction, data: bytes, **extra: Any) -> str:
    """The JSON line (no newline) for one capture record."""
    return json.dumps({"t": round(t, 6), "dir": direction, "hex": data.hex(), **extra})


class CaptureWriter:
    """Appends capture records to a file, one flushed line each; thread-safe.

    The directory is made and checked at once (CaptureError, one line). The
    file is opened at once too, or with `lazy=True` by the first record.
    """

    def __init__(self, path: str | os.PathLike[str], *, lazy: bool = False) -> None:
        self.path = Path(path)
        self._file: IO[str] | None = None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if self.path.is_dir():
                raise IsADirectoryError(errno.EISDIR, "is a directory")
            target = self.path if self.path.exists() else self.path.parent
            if not os.access(target, os.W_OK):
                raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))
            if not lazy:
                self._file = self._open()
        except OSError as e:
            raise self._error(e) from None
        self._lock = threading.Lock()
        self._closed = False
        self.failed: str | None = None
        """Why writing stopped (disk full, ...), or None while all is well."""

    def _open(self) -> IO[str]:
        # Line buffering: every record reaches the OS as soon as it is written.
        return open(self.path, "a", encoding="utf-8", buffering=1)  # noqa: SIM115 - close()

    def _error(self, e: OSError) -> CaptureError:
        return CaptureError(
            f"cannot write capture file {self.path}: {e.strerror or e}; "
            "name another with --record FILE or turn capture off with --no-record"
        )

    def write(self, t: float, direction: Direction, data: bytes, **extra: Any) -> None:
        """Append one record; a write failure stops the capture instead of raising."""
        line = encode_record(t, direction, data, **extra) + "\n"
        with self._lock:
            if self._closed:
                return
            try:
                if self._file is None:
                    self._file = self._open()
                self._file.write(line)
            except OSError as e:
                self.failed = f"capture stopped: cannot write {self.path}: {e.strerror or e}"
                self._close_locked()

    def close(self) -> None:
        with self._lock:
            self._close_locked()

    def _close_locked(self) -> None:
        self._closed = True
        if self._file is not None:
            with contextlib.suppress(OSError):
                self._file.close()
            self._file = None


def parse_record(text: str, line: int = 0, where: str = "capture") -> CaptureRecord:
    """One capture line as a record; raises CaptureError naming `where` and `line`."""

    def bad(why: str) -> CaptureError:
        return CaptureError(f"{where}:{line}: {why}")

    try:
        obj = json.loads(text)
    except ValueError as e:
        raise bad(f"not a JSON object ({e.msg})") from None
    if not isinstance(obj, dict):
        raise bad("not a JSON object")
    t, direction, hexdata = obj.pop("t", None), obj.pop("dir", None), obj.pop("hex", None)
    if isinstance(t, bool) or not isinstance(t, int | float):
        raise bad('"t" must be a number (unix seconds)')
    if direction not in ("tx", "rx"):
        raise bad(f'"dir" must be "tx" or "rx", got {direction!r}')
    if not isinstance(hexdata, str):
        raise bad('"hex" must be a string of hex digits')
    try:
        data = bytes.fromhex(hexdata)
    except ValueError:
        raise bad(f'"hex" is not hex digits: {hexdata[:40]!r}') from None
    return CaptureRecord(float(t), direction, data, line, obj)


def read_capture(path: str | os.PathLike[str]) -> Iterator[CaptureRecord]:
    """Yield the records of a capture file in order; blank lines are skipped.

    Raises CaptureError (one line: file, line number, what is wrong) for a file
    that cannot be opened or a line that is not a capture record. A last line
    cut short by a crash is reported like any other bad line.
    """
    where = str(path)
    try:
        f = open(path, encoding="utf-8")  # noqa: SIM115 - closed below
    except OSError as e:
        raise CaptureError(f"cannot read capture file {where}: {e.strerror or e}") from None
    with f:
        try:
            for n, text in enumerate(f, start=1):
                if text.strip():
                    yield parse_record(text, n, where)
        except UnicodeDecodeError:
            raise CaptureError(f"{where}: not a capture file (not UTF-8 text)") from None
