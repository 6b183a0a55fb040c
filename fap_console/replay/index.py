"""A capture's index: checkpoints of the replay engine every few seconds of capture time,
with the file offset to read on from, the marks (errors, control changes, arming), the
log events, and what was wrong with the file (bad lines, time running backwards).

It is built in one streaming pass, on a thread of its own while a replay shows (the
timeline's marks fill in as it goes, `progress` says how far it got), and cached in
the state directory, keyed by the file's path, size and modification time, so that the
second open of a file is instant. The cache is this program's own pickle in the user's
own state directory (a checkpoint is a pickled core): a file there that does not load,
or is for another file, is ignored and made again.

A checkpoint's core bytes are not in memory but in a `CheckpointStore` (checkpoints.py):
a temporary file while the index is built, the cache file itself once it is read from
there. The cache file is the header, the index's pickle, then the checkpoints' bytes
(the region) as the store held them, so the refs hold in both; the header gives the
region's length and CRC, and a file whose region is cut short or is not the one saved
with the index is no cache. A later rewrite of the cache (another process's) replaces
its name, not the file this process reads on the descriptor it holds.
"""

from __future__ import annotations

import bisect
import contextlib
import os
import pickle
import threading
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

from ..capture.records import BadLine, CaptureRecord, TimeBack, is_closing, state_dir
from ..config import ConsoleConfig
from ..events import ArmChanged, ClientEvent, ControlChanged, Traffic
from ..state import ArmState
from .checkpoints import CheckpointStore, Ref, StoreClosed
from .engine import LOG_KEPT, TRAFFIC_KEPT, EngineState, ReplayEngine, is_trouble
from .source import CaptureSource

CHECKPOINT_SECONDS = 0.5
"""Capture seconds between checkpoints: a seek replays at most this much before it shows
the moment (the traffic pane's worth before the checkpoint comes after). Half a second:
an hour's seek played up to ~575 records at 1 s (15 ms here) and plays up to ~290; the
hour's checkpoints take 33 MB instead of 17."""

VERSION = 3
"""Of the cached index's layout (and of what a checkpoint holds)."""

MarkKind = Literal["error", "control", "arm", "disarm"]


@dataclass(frozen=True)
class Mark:
    t: float
    kind: MarkKind
    text: str


@dataclass(frozen=True)
class Checkpoint:
    """The engine just after the record on `line` (whose time is `t`), and where the
    file goes on."""

    t: float
    offset: int
    line: int
    core: Ref
    """Where the mirror core's bytes are in the index's store (`Index.core`)."""
    state: EngineState
    traffic: int
    """Traffic events before it."""
    log: int
    """Log events before it (how many of `Index.log`)."""


@dataclass
class Index:
    """See the module docstring; filled in by `build` (on any thread), read by a player."""

    path: Path
    size: int = 0
    mtime: float = 0.0
    start: float = 0.0
    end: float = 0.0
    """Time of the last record indexed."""
    offset: int = 0
    """Bytes of the file indexed (whole lines)."""
    line: int = 0
    records: int = 0
    closed: bool = False
    """The closing record was read: nothing more comes."""
    done: bool = False
    """The whole file (as it was) is indexed."""
    checkpoints: list[Checkpoint] = field(default_factory=list)
    marks: list[Mark] = field(default_factory=list)
    log: list[tuple[int, ClientEvent] | None] = field(default_factory=list)
    """Every log event (numbered) a seek may need to show; older ones are dropped."""
    bad: Counter[str] = field(default_factory=Counter)
    """Bad lines by why."""
    first_bad: int | None = None
    """Line number of the first bad line."""
    backs: int = 0
    """Records stamped before the record above them (read as at that record's time)."""
    first_back: int | None = None
    tx_frames: int = 0
    rx_frames: int = 0
    errors: int = 0
    """Errors on the wire and link losses (not refusals, not a clean close)."""
    error_kinds: Counter[str] = field(default_factory=Counter)
    """The same by kind (`ErrorKind` names)."""
    armed: int = 0
    """Times armed."""
    port: str = ""
    every: float = CHECKPOINT_SECONDS
    """Capture seconds between checkpoints."""
    kept: tuple[int, int] = (LOG_KEPT, TRAFFIC_KEPT)
    """The log and traffic events a view keeps (engine.History)."""
    store: CheckpointStore | None = field(default=None, repr=False, compare=False)
    """The checkpoints' core bytes (none: an index with no checkpoints); not pickled
    with the index (`save` writes its bytes after it)."""

    def __getstate__(self) -> dict[str, object]:
        state = dict(self.__dict__)
        state["store"] = None
        return state

    def core(self, cp: Checkpoint) -> bytes:
        """The mirror core's bytes of `cp` (StoreClosed once the index is closed)."""
        assert self.store is not None, "an index with checkpoints has a store"
        return self.store.get(cp.core)

    def close(self) -> None:
        """Let the checkpoints' file go; idempotent."""
        if self.store is not None:
            self.store.close()

    def progress(self) -> float:
        """How much of the file is indexed, 0 to 1."""
        if self.done or self.size <= 0:
            return 1.0
        return min(self.offset / self.size, 1.0)

    def checkpoint_for(self, t: float) -> Checkpoint | None:
        """The latest checkpoint at or before `t` (None: play from the start): a seek
        restores it, plays the rest, and has what a view shows at `t` but for the
        traffic before the checkpoint (`traffic_from`)."""
        i = bisect.bisect_right(self.checkpoints, t, key=lambda c: c.t) - 1
        return self.checkpoints[i] if i >= 0 else None

    def traffic_from(self, cp: Checkpoint, need: int) -> Checkpoint | None:
        """The latest checkpoint with at least `need` traffic events between it and `cp`
        (None: the start), to play from to `cp` for the traffic before it."""
        cps = self.checkpoints
        i = bisect.bisect_right(cps, cp.traffic - need, key=lambda c: c.traffic) - 1
        return cps[i] if i >= 0 else None

    def log_before(self, cp: Checkpoint) -> list[tuple[int, ClientEvent]]:
        """The log events a view shows at `cp` (the last LOG_KEPT before it)."""
        kept = self.log[max(0, cp.log - self.kept[0]) : cp.log]
        return [e for e in kept if e is not None]


class Indexer:
    """Builds an `Index` by playing the capture once; `run` on a thread, `stop` any time."""

    def __init__(
        self,
        source: CaptureSource,
        config: ConsoleConfig,
        *,
        checkpoints: bool = True,
        every: float = CHECKPOINT_SECONDS,
        kept: tuple[int, int] = (LOG_KEPT, TRAFFIC_KEPT),
        whole_file: bool = False,
    ) -> None:
        self.source = source
        self.checkpoints = checkpoints
        self.whole_file = whole_file
        """Read past a closing record (a summary of the file: junk after a clean close,
        a session appended with --record); a replay's index ends where its playing does."""
        self.config = config
        self.index = Index(
            source.path, source.size, source.mtime, start=source.start, every=every, kept=kept
        )
        if checkpoints:
            # Beside the cache the bytes are copied to (a disk; /tmp may be memory), else
            # in the system's temporary directory; the store's file is made at the first.
            self.index.store = CheckpointStore((cache_dir(), None))
        self._stop = threading.Event()
        self.changed = threading.Condition()
        """Notified whenever the index grows (a seek waits on it)."""
        self._numbered = 0
        self._armed = ArmState.DISARMED
        self._engine = ReplayEngine(config, capture_path=os.fspath(source.path), sink=self._take)
        self._reader = source.lines(final=False)
        self._next_checkpoint = -float("inf")
        self._traffic = 0
        self._pruned = 0
        self.failure: Exception | None = None
        """What stopped the indexing (a bug: the capture's own faults are bad lines)."""

    def stop(self) -> None:
        self._stop.set()

    @property
    def stopped(self) -> bool:
        return self._stop.is_set()

    def _take(self, event: ClientEvent) -> None:
        n = self._numbered
        self._numbered += 1
        if isinstance(event, Traffic):
            self._traffic += 1
            return
        index = self.index
        index.log.append((n, event))
        if is_trouble(event):
            index.errors += 1
            index.error_kinds[event.kind.name] += 1
            index.marks.append(Mark(event.t, "error", event.message))
        elif isinstance(event, ControlChanged):
            index.marks.append(Mark(event.t, "control", event.new.value))
        elif isinstance(event, ArmChanged) and event.state is not self._armed:
            self._armed = event.state
            index.armed += event.state is ArmState.ARMED
            armed = event.state is ArmState.ARMED
            index.marks.append(Mark(event.t, "arm" if armed else "disarm", event.state.value))

    def run(self, final: bool = False) -> Index:
        """Index what the file holds now (to its end, or until stopped); `final` reads a
        last line with no newline as cut off rather than still being written."""
        index, engine = self.index, self._engine
        self._reader.final = final
        step = 0
        try:
            for item in self._reader:
                if self._stop.is_set():
                    break
                if isinstance(item, CaptureRecord):
                    if is_closing(item):
                        index.closed = True
                        if not self.whole_file:
                            break
                        # What follows (junk, a session appended with --record to the
                        # same file) is the file's too, and a bad line there as broken
                        # as one before it (`captures` called such a file clean).
                        continue
                    index.closed = False
                    engine.feed_one(item)
                    index.records += 1
                    index.end = item.t
                    if self.checkpoints and item.t >= self._next_checkpoint:
                        self._checkpoint(item)
                elif isinstance(item, BadLine):
                    if item.cut_off and item.looks_like_record:
                        continue  # the run ended while writing it: not a bad line
                    index.bad[item.why] += 1
                    if index.first_bad is None:
                        index.first_bad = item.number
                elif isinstance(item, TimeBack):
                    index.backs += 1
                    if index.first_back is None:
                        index.first_back = item.number
                step += 1
                if step >= 2048:
                    step = 0
                    self._publish()
                    if self._stop.is_set():
                        break
        except Exception as e:  # a thread has no one to raise to: the player says it
            if self._stop.is_set():
                return index  # closed under it (its store too): stopped, not failed
            self.failure = e
            index.done = True
            self._publish()
            return index
        index.port = engine.port
        index.tx_frames, index.rx_frames = engine.tx_frames, engine.rx_frames
        if not self._stop.is_set():
            index.done = True  # the whole file, as it is now (a growing one goes on later)
        self._publish()
        return index

    def _checkpoint(self, record: CaptureRecord) -> None:
        index = self.index
        self._next_checkpoint = record.t + index.every
        r = self._reader
        core, state = self._engine.checkpoint()
        assert index.store is not None
        cp = Checkpoint(
            record.t,
            r.offset,
            r.line,
            index.store.put(core),
            state,
            self._traffic,
            len(index.log),
        )
        index.checkpoints.append(cp)
        # Log events no checkpoint's history reaches are dropped (a flat memory even
        # when every reply is an error): those since the checkpoint before this one
        # that are not among the last LOG_KEPT before this one.
        for i in range(self._pruned, cp.log - index.kept[0]):
            index.log[i] = None
        self._pruned = cp.log

    def _publish(self) -> None:
        index = self.index
        index.offset, index.line = self._reader.offset, self._reader.line
        with self.changed:
            self.changed.notify_all()


# -- the cache ------------------------------------------------------------------------------
def cache_dir() -> Path:
    return state_dir() / "replay-index"


def cache_path(path: Path) -> Path:
    # Here, not at the top: OpenSSL's hashes load in 3-8 ms, and only the index's thread
    # needs them, once the replay's first screen is up.
    import hashlib

    key = hashlib.sha256(os.fsencode(path.resolve())).hexdigest()[:32]
    return cache_dir() / f"{key}.pickle"


def load_cached(source: CaptureSource, like: Index) -> Index | None:
    """The cached index of this very file (same size and time) made as `like` would
    be (its checkpoints as often, as much history), if there is one; its checkpoints
    are read from the cache file (held open: close the index)."""
    try:
        f = cache_path(source.path).open("rb")
    except OSError:
        return None
    try:
        header = pickle.load(f)  # noqa: S301 - this program's own cache (module docstring)
        this = (VERSION, os.fspath(source.path.resolve()), source.size, source.mtime)
        if not (isinstance(header, tuple) and len(header) == 6 and header[:4] == this):
            raise ValueError("another file's index, or another layout")
        length, crc = header[4:]
        index = pickle.load(f)  # noqa: S301
        if not isinstance(index, Index) or not index.done:
            raise ValueError("not a whole index")
        if (index.every, index.kept) != (like.every, like.kept):
            raise ValueError("made with other settings")
        if any(at < 0 or at + n > length for at, n in (cp.core for cp in index.checkpoints)):
            raise ValueError("a checkpoint outside the region")
        index.store = CheckpointStore.opened(f, f.tell(), length, crc)
    except Exception:  # a partial, damaged or foreign file: make it again
        f.close()
        return None
    return index


def save(index: Index) -> None:
    """Cache a finished index; a state directory that cannot be written is no error."""
    if not index.done:
        return
    where = cache_path(index.path)
    store = index.store or CheckpointStore()
    header = (
        VERSION,
        os.fspath(index.path.resolve()),
        index.size,
        index.mtime,
        store.length,
        store.crc,
    )
    with contextlib.suppress(OSError, StoreClosed):  # StoreClosed: the player closed
        where.parent.mkdir(parents=True, exist_ok=True)
        part = where.with_suffix(f".{os.getpid()}.part")
        try:
            with part.open("wb") as f:
                pickle.dump(header, f, pickle.HIGHEST_PROTOCOL)
                pickle.dump(index, f, pickle.HIGHEST_PROTOCOL)
                store.copy_to(f)
            os.replace(part, where)
        finally:
            part.unlink(missing_ok=True)  # a full disk: no half-written file left
