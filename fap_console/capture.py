"""Capture files: every byte each way, one JSON object per line, and a reader for them.

A line is `{"t": <unix seconds>, "dir": "tx"|"rx", "hex": "003aaa"}` plus any
extra keys. The writer flushes each line as it is written, so a crash or a
`kill -9` loses at most the line being written; a lazy writer (the client's)
creates the file with its first line, so a run that never talked to a board
(a bad port) leaves no empty file behind. The reader reports a bad line by
file and line number.

A clean close ends the file with a closing record,
`{"t": ..., "dir": "rx", "hex": "", "end": "closed", "records": N}`: zero bytes
received, so a reader that knows nothing of it (an older `decode`, a script
joining the bytes) takes it in its stride, while `decode` knows that a file
without one ended early (killed, disk full, or still being written). A file
that can no longer be written stops the capture, never the console: the writer
keeps why (`failure`) for the console to say.
"""

from __future__ import annotations

import contextlib
import errno
import getpass
import json
import os
import re
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import IO, Any, Literal

import platformdirs

from .errors import CaptureError

Direction = Literal["tx", "rx"]

APP_NAME = "fap-console"

END_KEY = "end"
"""The key that marks a closing record (its value says how the capture ended: "closed")."""

_SHORT = {
    errno.ENOSPC: "no space left",
    errno.EDQUOT: "disk quota exceeded",
    errno.EFBIG: "file too large",
    errno.EACCES: "permission denied",
    errno.EPERM: "permission denied",
    errno.EROFS: "read-only file system",
    errno.EIO: "I/O error",
    errno.ENOTDIR: "not a directory",
    errno.EISDIR: "is a directory",
    errno.ENOENT: "no such directory",
}
"""A few words for the status line; the log and stderr get the system's own words too."""


@dataclass(frozen=True)
class CaptureFailure:
    """Why a capture could not be made, or stopped; what it holds."""

    path: Path
    reason: str
    """A few words ("no space left") for where there is little room."""
    message: str
    """One line saying what failed, since when, and what the file holds."""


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
    """The user's state directory for fap-console, the one place that says where it is.

    platformdirs' user state directory: `$XDG_STATE_HOME/fap-console` (an absolute
    one) else `~/.local/state/fap-console` on Linux, `~/Library/Application
    Support/fap-console` on macOS, `%LOCALAPPDATA%\\fap-console` on Windows. An empty
    (or relative) HOME counts as unset: the password database's home is used, never
    `/.local/state`. With no home at all, a directory of the user's own under the
    system's temporary directory.
    """
    try:
        return Path(platformdirs.user_state_dir(APP_NAME, appauthor=False))
    except RuntimeError:  # no usable HOME and no password-database entry (a bare container)
        user = os.getuid() if hasattr(os, "getuid") else getpass.getuser()
        return Path(tempfile.gettempdir()) / f"{APP_NAME}-{user}"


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


def is_closing(record: CaptureRecord) -> bool:
    """Is this the closing record a clean close writes last?"""
    return END_KEY in record.extra and not record.data


def short_reason(error: OSError) -> str:
    """A few words for an OS error: "no space left", "permission denied"."""
    if error.errno in _SHORT:
        return _SHORT[error.errno]
    text = error.strerror or str(error) or type(error).__name__
    return text[:1].lower() + text[1:]


class CaptureUnwritable(CaptureError):
    """The capture file cannot be made at all (its directory is not one, no permission)."""

    def __init__(self, failure: CaptureFailure) -> None:
        super().__init__(failure.message)
        self.failure = failure


class CaptureWriter:
    """Appends capture records to a file, one flushed line each; thread-safe.

    The directory is made and checked at once (CaptureError, one line). The
    file is opened at once too, or with `lazy=True` by the first record. A
    write that fails stops the capture: `failure` says why, and nothing raises.
    """

    def __init__(self, path: str | os.PathLike[str], *, lazy: bool = False) -> None:
        self.path = Path(path)
        self._file: IO[str] | None = None
        self._lock = threading.Lock()
        self._closed = False
        self.records = 0
        """Records written in full (the closing record not counted)."""
        self.failure: CaptureFailure | None = None
        """Why writing stopped (disk full, ...), or None while all is well."""
        try:
            parent = self.path.parent
            if parent.exists() and not parent.is_dir():
                raise NotADirectoryError(errno.ENOTDIR, os.strerror(errno.ENOTDIR))
            parent.mkdir(parents=True, exist_ok=True)
            if self.path.is_dir():
                raise IsADirectoryError(errno.EISDIR, "is a directory")
            target = self.path if self.path.exists() else parent
            if not os.access(target, os.W_OK):
                raise PermissionError(errno.EACCES, os.strerror(errno.EACCES))
            if not lazy:
                self._file = self._open()
        except OSError as e:
            message = (
                f"capture off: cannot create capture file {self.path}: {e.strerror or e} "
                "(name another with --record FILE, or --no-record)"
            )
            raise CaptureUnwritable(CaptureFailure(self.path, short_reason(e), message)) from None

    @property
    def failed(self) -> str | None:
        """The failure's one line, or None."""
        return self.failure.message if self.failure is not None else None

    def _open(self) -> IO[str]:
        # Line buffering: every record reaches the OS as soon as it is written.
        return open(self.path, "a", encoding="utf-8", buffering=1)  # noqa: SIM115 - close()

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
                self._fail(e, t)
                return
            self.records += 1

    def close(self, t: float | None = None) -> None:
        """Write the closing record (if anything was recorded) and close; idempotent."""
        with self._lock:
            if self._closed:
                return
            if self._file is not None and self.failure is None:
                when = time.time() if t is None else t
                line = encode_record(when, "rx", b"", **{END_KEY: "closed"}, records=self.records)
                try:
                    self._file.write(line + "\n")
                    self._file.flush()
                except OSError as e:
                    self._fail(e, when)
            self._close_locked()

    def _fail(self, e: OSError, t: float) -> None:
        why = f"cannot write {self.path}: {e.strerror or e}"
        if self.records:
            at = datetime.fromtimestamp(t).strftime("%H:%M:%S")
            message = (
                f"capture stopped at {at}: {why}; the file holds only the first "
                f"{self.records} records"
            )
        else:
            message = f"capture failed: {why}; nothing was recorded"
        self.failure = CaptureFailure(self.path, short_reason(e), message)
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
        why = e.msg if isinstance(e, json.JSONDecodeError) else str(e)
        raise bad(f"not a JSON object ({why})") from None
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
    """Yield the records of a capture file in order; blank lines and closing records
    (no bytes: see the module docstring) are skipped.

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
                    record = parse_record(text, n, where)
                    if not is_closing(record):
                        yield record
        except UnicodeDecodeError:
            raise CaptureError(f"{where}: not a capture file (not UTF-8 text)") from None
