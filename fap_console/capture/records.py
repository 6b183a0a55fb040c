"""Capture files: every byte each way, one JSON object per line, and a reader for them.

A line is `{"t": <unix seconds>, "dir": "tx"|"rx", "hex": "003aaa"}` plus any
extra keys. The writer flushes each line as it is written, so a crash or a
`kill -9` loses at most the line being written; a lazy writer (the client's)
creates the file with its first line, so a run that never talked to a board
(a bad port) leaves no empty file behind. The reader reports a bad line by
file and line number.

A clean close ends the file with a closing record,
`{"t": ..., "dir": "rx", "hex": "", "end": "closed", "records": N, "summary": {...}}`:
zero bytes received, so a reader that knows nothing of it (an older `decode`, a
script joining the bytes) takes it in its stride, while `decode` knows that a file
without one ended early (killed, disk full, or still being written). Its summary
(`Tally.summary`: start, end, port, frames, errors by kind, link losses, armed
spans, and the bytes before it) lets `captures` read a file's last line instead of
the whole file. A file that can no longer be written stops the capture, never the
console: the writer keeps why (`failure`) for the console to say.
"""

from __future__ import annotations

import contextlib
import errno
import functools
import getpass
import json
import math
import os
import re
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import IO, Any, Literal, NamedTuple, cast

import platformdirs

from .. import display_text
from ..errors import CaptureError, LossKind
from ..protocol import ErrorCode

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


class CaptureRecord(NamedTuple):
    """One line of a capture: bytes that crossed the wire in one direction.

    A named tuple, not a dataclass: an hour's capture is two million of them, read
    one by one, and a tuple is made in a third of a frozen dataclass's time."""

    t: float
    """Wall-clock time (unix seconds) the bytes were written or read."""
    dir: Direction
    data: bytes
    line: int = 0
    """Line number in the file (1-based; 0 when not read from a file)."""
    extra: dict[str, Any] = {}  # noqa: RUF012 - never changed in place (a NamedTuple default)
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


SUMMARY_KEY = "summary"
"""The closing record's key for the session's summary (`Tally.summary`)."""


@dataclass
class Tally:
    """What a writer saw go by, for the closing record's summary: the times, the port,
    link losses and armed spans come from the records and notes themselves; frames and
    errors by kind are the client's own counts, handed over at close."""

    start: float | None = None
    end: float | None = None
    port: str = ""
    link_losses: int = 0
    armed_times: int = 0
    armed_seconds: float = 0.0
    _armed_since: float | None = None
    written: int = 0
    """Bytes written (whole lines), so a reader can tell the file was changed since."""

    def add(self, t: float, data: bytes, extra: dict[str, Any], size: int) -> None:
        t = round(t, 6)  # as the record has it (encode_record)
        if self.start is None:
            self.start = t
        self.end = t if self.end is None else max(self.end, t)
        self.written += size
        if data:
            return
        note = extra.get("note")
        if note == "link":
            if isinstance(extra.get("port"), str) and not self.port:
                self.port = extra["port"]
            if link_loss(extra) not in (None, LossKind.CLOSED):
                self.link_losses += 1
        elif note == "arm":
            armed = extra.get("state") == "ARMED"
            if armed and self._armed_since is None:
                self._armed_since = t
                self.armed_times += 1
            elif not armed and self._armed_since is not None:
                self.armed_seconds += max(t - self._armed_since, 0.0)
                self._armed_since = None

    def summary(self, counts: dict[str, Any] | None) -> dict[str, Any]:
        """The closing record's summary; `counts` the client's frames and errors."""
        armed = self.armed_seconds
        if self._armed_since is not None and self.end is not None:
            armed += max(self.end - self._armed_since, 0.0)
        out: dict[str, Any] = {
            "start": self.start,
            "end": self.end,
            "port": self.port,
            "link_losses": self.link_losses,
            "armed": {"times": self.armed_times, "seconds": round(armed, 6)},
            "bytes": self.written,
        }
        return {**out, **(counts or {})}


def link_loss(note: dict[str, Any]) -> LossKind | None:
    """Why a link note's link went down, as a value: its `loss` member (written since the
    link's events carry it); None for a note that does not say the link went down.

    The one compatibility parse: a capture written before notes had `loss` tells the
    console's own close from a loss only by its detail, then the token "closed" (the
    link's detail for LossKind.CLOSED, as a format token, not a sentence); any other
    detail there was the link lost. An unknown `loss` is a loss too.
    """
    if note.get("state") != "DISCONNECTED":
        return None
    loss = note.get("loss")
    if loss is None:
        old_closed = note.get("detail") == LossKind.CLOSED.value
        return LossKind.CLOSED if old_closed else LossKind.LOST
    try:
        return LossKind(loss) if isinstance(loss, str) else LossKind.LOST
    except ValueError:
        return LossKind.LOST


def expect_text(codes: Iterable[int]) -> str:
    """A sent frame's expected error answers (`Outgoing.expect`) as a record's `expect`
    member holds them, one string a frame: "fd", "fe", "" (none)."""
    return "".join(f"{c:02x}" for c in sorted(codes, reverse=True))


def expect_codes(text: object) -> frozenset[ErrorCode]:
    """`expect_text`'s codes back; nothing for what is not such a string (a hand-made or
    older line expects nothing: its error answers count as errors)."""
    if type(text) is not str or len(text) % 2 or len(text) > 6:
        return frozenset()
    try:
        return frozenset(ErrorCode(int(text[i : i + 2], 16)) for i in range(0, len(text), 2))
    except ValueError:
        return frozenset()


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
        self.tally = Tally()
        """What went by, for the closing record's summary."""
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
                    self.tally.written = self._file.tell()  # appended to an older capture
                self._file.write(line)
            except OSError as e:
                self._fail(e, t)
                return
            self.records += 1
            self.tally.add(t, data, extra, len(line.encode()))

    def close(self, t: float | None = None, counts: dict[str, Any] | None = None) -> None:
        """Write the closing record (if anything was recorded) and close; idempotent.

        `counts` (the client's frames and errors by kind) go into its summary."""
        with self._lock:
            if self._closed:
                return
            if self._file is not None and self.failure is None:
                when = time.time() if t is None else t
                summary = self.tally.summary(counts)
                line = encode_record(
                    when, "rx", b"", **{END_KEY: "closed"}, records=self.records,
                    **{SUMMARY_KEY: summary},
                )  # fmt: skip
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


# -- reading ------------------------------------------------------------------------------
MAX_T = 1e10
"""The latest time a record may carry (unix seconds: the year 2286); later, or before
1970, is a bad line, never a time to compute with."""

MAX_LINE = 1 << 16
"""A capture line is well under a kilobyte; a longer one is a bad line, read no further
(so a file with no newline at all never fills the memory)."""

TIME_SLACK = 0.001
"""Seconds a record may be stamped before the one above it and count as the same moment
(two threads stamp their records a moment before taking the writer's lock)."""

_loads: Callable[[bytes | str], Any]
try:  # orjson parses a record line in a seventh of the stdlib's time (docs/benchmarks.md)
    from orjson import loads as _loads
except ImportError:  # a platform with no wheel: the stdlib's, slower
    _loads = cast(Callable[[bytes | str], Any], json.loads)


class BadRecord(CaptureError):
    """A line that is not a capture record; `why` says what is wrong with it, `not_text`
    whether the line is not even UTF-8 text (no capture file at all, not a damaged one)."""

    def __init__(self, why: str, *, not_text: bool = False) -> None:
        super().__init__(why)
        self.why = why
        self.not_text = not_text


_new_record = tuple.__new__
"""Makes a CaptureRecord from its five fields in half the time of its constructor (which
is a Python function, for the defaults): two million records an hour are made."""

_HEX: dict[str, bytes] = {}
"""The bytes of hex strings a frame long or less, as read so far: most lines of a capture
carry one received byte, and looking it up is cheaper than checking and converting it."""

_HEX_KEPT = 4096
_HEX_LONGEST = 10


def record_of(raw: bytes | str, line: int = 0) -> CaptureRecord:
    """One capture line as a record; BadRecord (why, without file or line) otherwise."""
    try:
        obj = _loads(raw)
    except ValueError as e:  # orjson's JSONDecodeError and UnicodeDecodeError are ValueErrors
        if isinstance(e, UnicodeDecodeError) or "UTF-8" in str(e):
            raise BadRecord("not UTF-8 text", not_text=True) from None
        why = e.msg if isinstance(e, json.JSONDecodeError) else str(e)
        raise BadRecord(f"not a JSON object ({why})") from None
    except RecursionError:
        raise BadRecord("not a JSON object (nested too deep)") from None
    if type(obj) is not dict:
        raise BadRecord("not a JSON object")
    t, direction, hexdata = obj.pop("t", None), obj.pop("dir", None), obj.pop("hex", None)
    # The record as the writer makes it, checked in one go (exact types: this runs for
    # every line); anything else is checked field by field below, for the reason.
    if (
        type(t) is float
        and 0 <= t <= MAX_T
        and (direction == "rx" or direction == "tx")
        and type(hexdata) is str
    ):
        data = _HEX.get(hexdata)
        if data is not None:
            return _new_record(CaptureRecord, (t, direction, data, line, obj))
    return _checked_record(t, direction, hexdata, line, obj)


def _hex_bytes(hexdata: str) -> bytes | None:
    """The bytes `hexdata` spells, remembered if short; None if it is not hex digits."""
    try:
        data = bytes.fromhex(hexdata)
    except ValueError:
        return None
    if 2 * len(data) != len(hexdata):  # fromhex takes spaces too
        return None
    if len(hexdata) <= _HEX_LONGEST and len(_HEX) < _HEX_KEPT:
        _HEX[hexdata] = data
    return data


def _checked_record(
    t: object, direction: object, hexdata: object, line: int, extra: dict[str, Any]
) -> CaptureRecord:
    """The record of a line's fields, each checked in turn; BadRecord for the first wrong."""
    kind = type(t)
    if kind is not float and kind is not int:
        raise BadRecord('"t" must be a number (unix seconds)')
    assert isinstance(t, float | int)
    if not 0 <= t <= MAX_T:  # NaN fails this too
        raise BadRecord(f'"t" is out of range (unix seconds from 0 to {MAX_T:.0e}): {t!r:.40}')
    if direction != "tx" and direction != "rx":
        raise BadRecord(f'"dir" must be "tx" or "rx", got {shown(repr(direction), 40)}')
    if type(hexdata) is not str:
        raise BadRecord('"hex" must be a string of hex digits')
    assert isinstance(hexdata, str)
    data = _hex_bytes(hexdata)
    if data is None:
        raise BadRecord(f'"hex" is not hex digits: {shown(repr(hexdata), 40)}')
    return _new_record(
        CaptureRecord, (t if kind is float else float(t), direction, data, line, extra)
    )


def parse_record(text: str, line: int = 0, where: str = "capture") -> CaptureRecord:
    """One capture line as a record; raises CaptureError naming `where` and `line`."""
    try:
        return record_of(text, line)
    except BadRecord as e:
        raise CaptureError(f"{where}:{line}: {e.why}") from None


def shown(text: str, limit: int = 200) -> str:
    """`text` safe for a terminal (display_text's rule: control, format and bidi characters
    as escapes), at most `limit` characters. For what a capture says (ports, messages)."""
    if len(text) > limit:
        text = text[: limit - 1] + "…"
    return display_text.escape(text)


@dataclass(frozen=True)
class BadLine:
    """A line of a capture file that is no record."""

    number: int
    why: str
    """What is wrong with the line, without the file and line number."""
    cut_off: bool = False
    """The line has no newline: the last line of the file, as a killed run leaves it."""
    looks_like_record: bool = False
    """It starts like a capture record (`{`): a record cut short, not some other file."""
    not_text: bool = False
    """The line is not UTF-8 text (`BadRecord.not_text`)."""


@dataclass(frozen=True)
class TimeBack:
    """The record on line `number` is stamped `seconds` before the one above it: it is
    read as happening at that earlier record's time (time never runs backwards here)."""

    number: int
    seconds: float


Line = CaptureRecord | BadLine | TimeBack


Said = tuple[Direction, bytes, dict[str, Any]]
"""What a record says besides its time: its direction, bytes and other keys."""


class RecordBlock(NamedTuple):
    """Records on consecutive lines, the first on line `line`, as columns: a run of
    lines that are each a record in order, read at once (`CaptureLines.read_blocks`)."""

    line: int
    t: list[float]
    said: list[Said]
    """Shared by the records whose lines are the same after their times: never changed."""

    def record(self, number: int) -> CaptureRecord:
        """The record on line `number` (in the block)."""
        i = number - self.line
        direction, data, extra = self.said[i]
        return CaptureRecord(self.t[i], direction, data, number, dict(extra))

    def records(self) -> Iterator[CaptureRecord]:
        for i in range(len(self.t)):
            yield self.record(self.line + i)


BLOCK = MAX_LINE
"""Bytes `read_blocks` reads at once; a whole line in them is never too long a line."""

_PREFIX = b'{"t": '
_SEP = b', "dir": '
"""How the writer starts a line, and what follows the time (encode_record's order)."""
_EDGE = b"\n" + _PREFIX
_AFTER_EDGE = _SEP + b"\n"
_FLOATS = {float}

_SAID: dict[bytes, Said] = {}
"""What a line says after its time, by its bytes: a capture has a few hundred of them
(the bytes of each frame each way, the origins of the requests), each parsed once."""
_SAID_KEPT = 4096


def _said(rest: bytes) -> Said | None:
    """What a line `{"t": <time>, "dir": <rest>` says after its time, remembered; None
    unless that is a record's (with no second time in it)."""
    if b"\n" in rest:
        return None  # two lines, not one (`_block` counts the lines by their starts)
    try:
        obj = _loads(b'{"dir": ' + rest)  # the line's members after the time's
    except (ValueError, RecursionError):
        return None
    if type(obj) is not dict or "t" in obj:
        return None
    direction, hexdata = obj.pop("dir", None), obj.pop("hex", None)
    if (direction != "tx" and direction != "rx") or type(hexdata) is not str:
        return None
    data = _hex_bytes(hexdata)
    if data is None:
        return None
    if len(_SAID) >= _SAID_KEPT:
        _SAID.clear()
    said = _SAID[rest] = (cast(Direction, direction), data, obj)
    return said


class CaptureLines:
    """A capture file as a stream of records, bad lines and steps back in time, from a
    byte offset on; nothing is held but the line being read.

    `offset` and `line` say where the next read starts (after the last whole line
    read), `last_t` the time of the last record. With `final` False a last line with
    no newline is left unread (a capture still being written); with `final` True it is
    a bad line, `cut_off`. With `ordered` (the default) a record stamped before the one
    above it comes after a TimeBack, at that record's time; without, as it is written.
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        offset: int = 0,
        line: int = 0,
        last_t: float = -math.inf,
        *,
        final: bool = True,
        ordered: bool = True,
    ) -> None:
        self.path = Path(path)
        self.offset = offset
        self.line = line
        self.last_t = last_t
        self.final = final
        self.ordered = ordered

    def open(self) -> IO[bytes]:
        """The file at `offset`; CaptureError (one line) if it cannot be read."""
        where = str(self.path)
        try:
            f = self.path.open("rb")
        except FileNotFoundError:
            raise CaptureError(f"no such capture file: {where}") from None
        except IsADirectoryError:
            raise CaptureError(f"{where} is a directory, not a capture file") from None
        except OSError as e:
            raise CaptureError(f"cannot read capture file {where}: {e.strerror or e}") from None
        if self.offset:
            f.seek(self.offset)
        return f

    def __iter__(self) -> Iterator[Line]:
        with self.open() as f:
            yield from self.read(f)

    def read(self, f: IO[bytes]) -> Iterator[Line]:
        """The lines of `f` (opened by `open`) from `offset` on."""
        return self._lines(iter(functools.partial(f.readline, MAX_LINE), b""), f)

    def _lines(self, raws: Iterable[bytes], f: IO[bytes]) -> Iterator[Line]:
        """What each of `raws` (read from `f`, a line or up to MAX_LINE of one) says."""
        ordered = self.ordered
        for raw in raws:
            size = len(raw)
            if raw[-1] != 10:  # no newline at its end
                item = self._unended(raw, f)
                if item is not None:
                    yield item
                if item is None or item.cut_off:
                    return
                continue
            self.line = number = self.line + 1
            self.offset += size
            try:
                record = record_of(raw, number)
            except BadRecord as e:
                if not raw.isspace():  # a blank line is no record and no bad line either
                    looks = raw.lstrip().startswith(b"{")
                    yield BadLine(number, e.why, False, looks, e.not_text)
                continue
            t = record[0]
            if t < self.last_t and ordered:
                back = self.last_t - t
                if back > TIME_SLACK:
                    yield TimeBack(number, back)
                record = record._replace(t=self.last_t)
            else:
                self.last_t = t
            yield record

    def _unended(self, raw: bytes, f: IO[bytes]) -> BadLine | None:
        """A read with no newline at its end: a line too long to be a record (read past),
        or the last line, cut off (`final`) or still being written (left for later: None)."""
        size = len(raw)
        if size >= MAX_LINE:
            size += _skip_line(f)
            self.line += 1
            self.offset += size
            return BadLine(self.line, f"longer than {MAX_LINE // 1024} KB: not a record")
        if not self.final:
            f.seek(self.offset)  # a line still being written: read again next time
            return None
        self.line += 1
        self.offset += size
        return self._bad(raw, cut_off=True)

    def read_blocks(self, f: IO[bytes]) -> Iterator[RecordBlock | Line]:
        """What `read` gives, but each run of lines that are records as the writer writes
        them, in order, as a RecordBlock, BLOCK bytes at a time: their times parsed as
        one JSON array, the rest of each line looked up (`_block`), at under half the
        cost of line by line. After each item `offset`, `line` and `last_t` are as
        `read` leaves them after the same lines."""
        while True:
            chunk = f.read(BLOCK)
            if not chunk:
                return
            end = chunk.rfind(b"\n") + 1
            if not end:
                # Not one whole line in a block: this one is too long to be a record,
                # or the last, with no newline. Line by line, as `read` takes it.
                f.seek(self.offset)
                raw = f.readline(MAX_LINE)
                if not raw:
                    return
                if raw[-1] == 10:  # the file grew since: a whole line after all
                    yield from self._lines((raw,), f)
                    continue
                item = self._unended(raw, f)
                if item is None:
                    return  # still being written
                yield item
                if item.cut_off:
                    return
                continue
            if end < len(chunk):
                chunk = chunk[:end]
                f.seek(self.offset + end)
            block = self._block(chunk)
            if block is not None:
                yield block
            else:
                yield from self._lines((x + b"\n" for x in chunk.split(b"\n")[:-1]), f)

    def _block(self, chunk: bytes) -> RecordBlock | None:
        """The whole lines in `chunk` as a RecordBlock if each is a record as the writer
        writes it, in order; else None (they are taken line by line).

        Such a line is `{"t": <time>, "dir": <rest>`, and its rest is one of a few
        hundred (`_said`). Each line's start becomes `, "dir": ` and a newline, so one
        split cuts every line into its time and its rest. A piece holds a newline only
        at its start, after a line's start: if the times hold all n - 1 of them, the
        pieces alternate and each line had the one separator. The times are then parsed
        as one JSON array, by the parser that parses a line, so they are what it makes
        of them; a time that is not one number spoils the array or its count."""
        # Lines by their starts: a newline that starts none stays in a piece below, where
        # a time or a rest with a newline in it is no record's.
        n = chunk.count(_EDGE) + 1
        if not chunk.startswith(_PREFIX):
            return None
        pieces = chunk[len(_PREFIX) : -1].replace(_EDGE, _AFTER_EDGE).split(_SEP)
        if len(pieces) != 2 * n:
            return None
        times, rests = pieces[::2], pieces[1::2]
        joined = b",".join(times)
        if joined.count(b"\n") != n - 1:  # a newline starts each time but the first
            return None
        try:
            ts = _loads(b"[" + joined + b"]")  # (a newline is JSON's white space)
        except (ValueError, RecursionError):
            return None
        if type(ts) is not list or len(ts) != n or set(map(type, ts)) != _FLOATS:
            return None
        if self.ordered:
            if ts[0] < self.last_t or ts != sorted(ts):  # (sorted: n - 1 compares)
                return None  # time goes back here: line by line, for the TimeBack
            if ts[0] < 0 or ts[-1] > MAX_T:
                return None
        elif min(ts) < 0 or max(ts) > MAX_T:
            return None
        said: list[Said | None] = list(map(_SAID.get, rests))
        if None in said:  # a rest not seen before (or not a record's)
            for i, known in enumerate(said):
                if known is None:
                    known = said[i] = _said(rests[i])
                    if known is None:
                        return None
        block = RecordBlock(self.line + 1, ts, cast(list[Said], said))
        self.line += n
        self.offset += len(chunk)
        self.last_t = ts[-1]
        return block

    def _bad(self, raw: bytes, cut_off: bool) -> BadLine:
        looks = raw.lstrip().startswith(b"{")
        try:
            record_of(raw, self.line)
        except BadRecord as e:
            return BadLine(self.line, e.why, cut_off, looks, e.not_text)
        return BadLine(self.line, "no newline at its end: cut off", cut_off, looks)


def _skip_line(f: IO[bytes]) -> int:
    """Read past the rest of an overlong line; the bytes skipped."""
    skipped = 0
    while chunk := f.readline(MAX_LINE):
        skipped += len(chunk)
        if chunk.endswith(b"\n"):
            break
    return skipped


def read_capture(path: str | os.PathLike[str]) -> Iterator[CaptureRecord]:
    """Yield the records of a capture file in order; blank lines and closing records
    (no bytes: see the module docstring) are skipped.

    Raises CaptureError (one line: file, line number, what is wrong) for a file
    that cannot be opened or a line that is not a capture record. A last line
    cut short by a crash is reported like any other bad line.
    """
    where = str(path)
    lines = CaptureLines(path, ordered=False)
    try:
        f = open(path, "rb")  # noqa: SIM115 - closed below
    except OSError as e:
        raise CaptureError(f"cannot read capture file {where}: {e.strerror or e}") from None
    with f:
        for item in lines.read(f):
            if isinstance(item, BadLine):
                if item.not_text:
                    raise CaptureError(f"{where}: not a capture file (not UTF-8 text)")
                raise CaptureError(f"{where}:{item.number}: {item.why}")
            if isinstance(item, CaptureRecord) and not is_closing(item):
                yield item
