"""The player: a virtual clock over a capture, with play, pause, speed, seek and marks.

The capture is never held: an `Index` (index.py) is built as the file is read, on a
thread of its own with `background=True`, or cached from an earlier open. A seek
restores the engine from the nearest checkpoint before the moment and plays only what
lies between (`request_seek` does it on the player's own thread, so a view stays
live); playing on reads the file on from where the engine is. The end is the closing
record's (read from the file's last line), or what is indexed so far.
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Callable, Iterator

from ..capture.records import SUMMARY_KEY, CaptureLines, CaptureRecord, is_closing
from ..config import ConsoleConfig
from ..events import ClientEvent
from ..state import Snapshot
from .checkpoints import StoreClosed
from .engine import LOG_KEPT, TRAFFIC_KEPT, ReplayEngine
from .index import (
    CHECKPOINT_SECONDS,
    Checkpoint,
    Index,
    Indexer,
    Mark,
    MarkKind,
    load_cached,
    save,
)
from .source import CaptureSource, closing_record

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
"""The speeds `faster` and `slower` step through."""

PLAY_ON = 2.0
"""Capture seconds a seek forward plays on from where the engine is rather than restore
a checkpoint (it keeps the view's log as it is: its own notes too)."""

GROW_CHECK = 0.5
"""Seconds between looks at a capture still being written."""

__all__ = ["SPEEDS", "Mark", "MarkKind", "Player", "parse_at", "parse_speed", "span_text"]


def parse_speed(text: str) -> float:
    """ "4", "x4", "0.25": a speed from SPEEDS' range; ValueError (one line) otherwise."""
    try:
        value = float(text.strip().lower().removeprefix("x"))
    except ValueError:
        raise ValueError(f"bad speed {text!r}: give a number from 0.25 to 64, e.g. 4") from None
    if not SPEEDS[0] <= value <= SPEEDS[-1] or not math.isfinite(value):
        raise ValueError(f"bad speed {text!r}: it must be from 0.25 to 64")
    return value


def parse_at(text: str) -> float:
    """ "90", "1:30", "1:00:00.5": seconds from the capture's start; ValueError otherwise.
    Minutes and seconds after a colon are under 60 (the clock's own form, `span_text`)."""
    parts = text.strip().split(":")
    bad = ValueError(f"bad time {text!r}: give seconds from the start, or M:SS, H:MM:SS")
    if not 1 <= len(parts) <= 3 or any(not p.strip() for p in parts):
        raise bad
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise bad from None
    if not all(math.isfinite(v) for v in values) or any(v < 0 for v in values):
        raise ValueError(f"bad time {text!r}: it must be 0 or more seconds from the start")
    if any(not p.strip().isdigit() for p in parts[:-1]):
        raise bad  # hours and minutes are whole numbers
    if len(values) > 1 and (values[-1] >= 60 or (len(values) == 3 and values[1] >= 60)):
        raise ValueError(f"bad time {text!r}: minutes and seconds go up to 59")
    seconds = 0.0
    for v in values:
        seconds = seconds * 60 + v
    return seconds


def span_text(seconds: float) -> str:
    """`0:59.9`, `1:00:00.0`: M:SS.s, or H:MM:SS.s from an hour (the forms `--at` takes);
    tenths cut, not rounded, so 59.97 s is never shown as 0:60.0."""
    tenths = int(max(seconds, 0.0) * 10 + 1e-6)
    whole, tenth = divmod(tenths, 10)
    minutes, s = divmod(whole, 60)
    hours, minutes = divmod(minutes, 60)
    if hours:
        return f"{hours}:{minutes:02d}:{s:02d}.{tenth}"
    return f"{minutes}:{s:02d}.{tenth}"


class Player:
    """Where the replay is, how fast it goes, and the engine that shows that moment."""

    def __init__(
        self,
        source: CaptureSource,
        config: ConsoleConfig,
        *,
        background: bool = False,
        every: float = CHECKPOINT_SECONDS,
        kept: tuple[int, int] = (LOG_KEPT, TRAFFIC_KEPT),
    ) -> None:
        self.source = source
        self.config = config
        closing = closing_record(source.path, source.size)
        summary = closing.extra.get(SUMMARY_KEY) if closing is not None else None
        end = summary.get("end") if isinstance(summary, dict) else None
        if not isinstance(end, int | float) and closing is not None:
            end = closing.t  # an older closing record: the close came just after the end
        self._closing_end = (
            float(end) if isinstance(end, int | float) and source.start <= end < math.inf else None
        )
        """The end the closing record gives, until the index reaches it."""
        self.kept = kept
        self.indexer = Indexer(source, config, every=every, kept=kept)
        # The cache of an hour-long capture takes a moment to load: in the background too.
        cached = None if background else load_cached(source, self.indexer.index)
        if cached is not None:
            self.indexer.index.close()
            self.indexer.index = cached
        self.index: Index = self.indexer.index
        self.position = self.start
        self.speed = 1.0
        self.playing = False
        self.epoch = 0
        """Grows whenever the engine is rebuilt (a seek back): a view starts its log again."""
        self._lock = threading.RLock()
        """Held while the engine moves (a seek on the player's thread, or a tick)."""
        self._wanted: float | None = None
        self._seeking = False
        self._wake = threading.Condition()
        self._closed = False
        self.on_seeked: Callable[[], None] | None = None
        """Called on the player's thread when a requested seek is done (a view repaints)."""
        self._shown: Snapshot | None = None
        self._short: tuple[ReplayEngine, Checkpoint] | None = None
        """The engine a seek restored from a checkpoint with less than a traffic pane's
        worth of traffic after it, and that checkpoint: the traffic before it is still to
        be played (`complete_traffic`)."""
        self._traffic_asked = False
        self.traffic_epoch = 0
        """Grows when a seek's traffic from before its checkpoint joins the history: a
        view shows the traffic again."""
        self.engine = self._fresh_engine()
        self._lines = self.source.lines()
        self._items: Iterator[object] | None = None
        self._ahead: CaptureRecord | None = None
        self._threads: list[threading.Thread] = []
        self._play_to(self.engine, self.start)  # the first moment: a few records at most
        if background:
            self._spawn(self._index_loop, "replay-index")
        elif cached is None:
            self.indexer.run()
            if self.indexer.failure is None:  # a bug's partial index is not the file's
                save(self.index)
        if background:
            self._spawn(self._seek_loop, "replay-seek")

    def _spawn(self, target: Callable[[], None], name: str) -> None:
        thread = threading.Thread(target=target, name=name, daemon=True)
        self._threads.append(thread)

    def go(self) -> None:
        """Start the background threads (`background`); idempotent. A view starts them once
        its first screen is drawn: indexing shares the interpreter with it, and would
        slow its start-up to half speed."""
        for thread in self._threads:
            if thread.ident is None:
                thread.start()

    def _fresh_engine(self) -> ReplayEngine:
        return ReplayEngine(self.config, capture_path=os.fspath(self.source.path), kept=self.kept)

    # -- what is known of the capture -------------------------------------------------------
    @property
    def start(self) -> float:
        return self.source.start

    @property
    def end(self) -> float:
        index = self.index
        if self._closing_end is not None and not index.done:
            return self._closing_end
        return max(index.end, self.start)

    @property
    def closed(self) -> bool:
        return self.index.closed or (self._closing_end is not None and not self.index.done)

    @property
    def marks(self) -> list[Mark]:
        return self.index.marks

    @property
    def indexing(self) -> float | None:
        """How much of the file is indexed (0 to 1) while it is being indexed, else None."""
        return None if self.index.done else self.index.progress()

    @property
    def seeking(self) -> bool:
        """A requested seek is still under way."""
        return self._wanted is not None or self._seeking

    @property
    def port(self) -> str:
        """The port the capture names (its link notes), as recorded."""
        first = self.source.first
        named = first.extra.get("port") if first is not None else None
        return self.index.port or self.engine.port or (named if isinstance(named, str) else "")

    @property
    def failure(self) -> Exception | None:
        return self.indexer.failure

    def close(self) -> None:
        """Stop indexing and seeking (the threads are daemons: nothing waits for them),
        and let the checkpoints' file go (a seek under way ends on StoreClosed)."""
        self._closed = True
        self.indexer.stop()
        self.index.close()
        self.indexer.index.close()
        with self._wake:
            self._wake.notify_all()
        with self.indexer.changed:
            self.indexer.changed.notify_all()

    # -- the background threads -------------------------------------------------------------
    def _index_loop(self) -> None:
        indexer = self.indexer
        cached = load_cached(self.source, indexer.index)
        if cached is not None:
            fresh, self.index = indexer.index, cached
            indexer.index = cached
            fresh.close()
            if self._closed:  # closed while the cache loaded: it may not have seen this one
                cached.close()
            with indexer.changed:
                indexer.changed.notify_all()
            return  # the very file indexed before (same size and time): nothing more to read
        saved = False
        while not indexer.stopped:
            index = indexer.run()
            if index.done and not saved and indexer.failure is None:
                saved = True
                save(index)
            if index.closed or indexer.failure is not None:
                return
            with self._wake:  # a capture still being written: look again in a while
                self._wake.wait(GROW_CHECK)

    def _seek_loop(self) -> None:
        while not self._closed:
            with self._wake:
                while self._wanted is None and not self._traffic_asked and not self._closed:
                    self._wake.wait()
                target, self._wanted = self._wanted, None
                self._seeking = target is not None
                if target is None:
                    self._traffic_asked = False
            if target is not None:
                # With a view, the moment first: it asks for the traffic before the
                # checkpoint once the moment is on its screen (`request_traffic`).
                try:
                    self.seek(target, complete=self.on_seeked is None)
                except StoreClosed:
                    return  # the player closed under it: nothing is shown any more
                finally:
                    self._seeking = False
                if self._wanted is None and self.on_seeked is not None:
                    self.on_seeked()
            elif not self._closed:
                try:
                    self.complete_traffic()
                except StoreClosed:
                    return

    def request_traffic(self) -> None:
        """Play the traffic a seek left out (`complete_traffic`) on the player's thread,
        now that the moment is shown (at once without that thread)."""
        if not any(thread.name == "replay-seek" for thread in self._threads):
            self.complete_traffic()
            return
        with self._wake:
            self._traffic_asked = True
            self._wake.notify_all()

    def request_seek(self, t: float) -> None:
        """Seek to `t` on the player's thread (`seeking` until done); the latest wins.
        Without that thread (`background` False) the seek is done at once."""
        if not any(thread.name == "replay-seek" for thread in self._threads):
            self.seek(t)
            return
        with self._wake:
            self._wanted = min(max(t, self.start), self.end)
            self._wake.notify_all()

    @property
    def aim(self) -> float:
        """Where the player is going: the pending seek's target, else the position."""
        wanted = self._wanted
        return wanted if wanted is not None else self.position

    def refresh(self) -> int:
        """Index what the file gained since (at once without a background thread); the
        number of new records."""
        before = self.index.records
        if not any(t.name == "replay-index" for t in self._threads) and not self.index.closed:
            self.indexer.run()
        return self.index.records - before

    # -- the clock --------------------------------------------------------------------------
    def _wait_indexed(self, t: float) -> None:
        """Until the index reaches `t` (or the file's end, or the player closes)."""
        changed = self.indexer.changed
        with changed:
            while not (self.index.done or self.index.end >= t or self._closed):
                if self.indexer.stopped:
                    return
                changed.wait(0.1)

    def seek(self, t: float, *, complete: bool = True) -> None:
        """Show the moment `t` (capture time, clamped to the capture). `complete` False:
        the traffic from before the checkpoint restored may be left for
        `complete_traffic`, so that the moment shows sooner (an hour's seek played ~550
        records before it showed anything, ~430 of them for the traffic pane's kept
        frames: about 290 traffic events a second there)."""
        if self._closed:
            return  # its checkpoints are gone: nothing is shown any more
        t = min(max(t, self.start), self.end)
        self._wait_indexed(t)
        t = min(t, self.end)
        with self._lock:
            engine = self.engine
            index = self.index
            cp = index.checkpoint_for(t)
            behind = t < engine.now
            far = cp is not None and cp.t > engine.now + PLAY_ON
            if behind or far:
                engine = self._restored(cp, t)
                self.engine = engine
                self.epoch += 1
                short = cp is not None and len(engine.history.traffic) < self.kept[1]
                self._short = (engine, cp) if short and cp is not None else None
            else:
                self._play_to(engine, t)
            self.position = t
            self._shown = None
        if complete:
            self.complete_traffic()

    def complete_traffic(self) -> bool:
        """The traffic from before the checkpoint the last seek restored, played from an
        earlier checkpoint (off the lock: the moment stays live) and put before the
        engine's own: its history is then what playing there keeps. True if it came."""
        short = self._short
        if short is None:
            return False
        engine, cp = short
        need = self.kept[1] - len(engine.history.traffic)
        if engine is not self.engine or need <= 0:
            with self._lock:
                if self._short is short:
                    self._short = None
            return False
        early = self.index.traffic_from(cp, need)
        side = self._fresh_engine()
        if early is not None:
            side.restore(self.index.core(early), early.state)
            lines = CaptureLines(self.source.path, early.offset, early.line, early.t, final=False)
        else:
            lines = self.source.lines()
        for item in lines:
            if self._closed or self._wanted is not None:
                return False  # a new seek first (this engine, if kept, is still short)
            if isinstance(item, CaptureRecord):
                if is_closing(item):
                    break
                side.feed_one(item)
                if lines.offset >= cp.offset:
                    break  # the checkpoint's own record: what comes after, the engine has
        with self._lock:
            if self._short is not short:
                return False
            self._short = None
            if engine is not self.engine:
                return False
            engine.history.prepend_traffic(side.history.traffic)
            self.traffic_epoch += 1
            return True

    def _restored(self, cp: Checkpoint | None, t: float) -> ReplayEngine:
        """A new engine restored from `cp` (None: the start) and played to `t`, the file
        read on from there."""
        engine = self._fresh_engine()
        if cp is not None:
            engine.restore(self.index.core(cp), cp.state, self.index.log_before(cp))
            lines = CaptureLines(self.source.path, cp.offset, cp.line, cp.t, final=False)
        else:
            lines = self.source.lines()
        self._drop_reader()
        self._lines = lines
        self._play_to(engine, t)
        return engine

    def _drop_reader(self) -> None:
        items, self._items, self._ahead = self._items, None, None
        close = getattr(items, "close", None)
        if close is not None:
            close()

    def _next_record(self) -> CaptureRecord | None:
        """The next record after the engine's (read ahead, kept until fed)."""
        if self._ahead is not None:
            return self._ahead
        for _ in range(2):
            if self._items is None:
                self._items = iter(self._lines)
            for item in self._items:
                if isinstance(item, CaptureRecord):
                    self._ahead = item
                    return item
            self._items = None  # at the end of the file as it is: read again if it grew
        return None

    def _play_to(self, engine: ReplayEngine, t: float) -> None:
        while (r := self._next_record()) is not None:
            if is_closing(r):
                if t >= self.end and not engine.ended:
                    engine.close()
                break
            if r.t > t:
                break
            engine.feed_one(r)
            self._ahead = None
        engine.advance(t, r)

    def seek_offset(self, seconds: float) -> None:
        """`--at`: seconds from the start."""
        self.seek(self.start + seconds)

    def tick(self, dt: float) -> None:
        """`dt` real seconds went by: move on at the speed, and stop at the end."""
        if not self.playing or self.seeking:
            return
        if not self._lock.acquire(blocking=False):
            return  # a seek is under way on the player's thread
        try:
            target = self.position + dt * self.speed
            if not self.index.done:
                target = min(target, self.index.end)  # wait at what is indexed so far
            elif target >= self.end and self.closed:
                self.playing = False
            self.seek(target)
        finally:
            self._lock.release()

    def step(self, seconds: float) -> None:
        self.seek(self.position + seconds)

    def find(
        self, kind: MarkKind | tuple[MarkKind, ...], forward: bool, at: float | None = None
    ) -> Mark | None:
        """The next (or previous) mark of `kind` from `at` (the position), or None."""
        kinds = (kind,) if isinstance(kind, str) else kind
        here = self.position if at is None else at
        eps = 1e-6
        marks = list(self.marks)
        if forward:
            return next((m for m in marks if m.kind in kinds and m.t > here + eps), None)
        return next((m for m in reversed(marks) if m.kind in kinds and m.t < here - eps), None)

    def jump(self, kind: MarkKind | tuple[MarkKind, ...], forward: bool) -> Mark | None:
        """Go to the next (or previous) mark of `kind`; None (and stay) if there is none."""
        found = self.find(kind, forward)
        if found is not None:
            self.seek(found.t)
        return found

    def faster(self) -> None:
        self.speed = next((s for s in SPEEDS if s > self.speed), SPEEDS[-1])

    def slower(self) -> None:
        self.speed = next((s for s in reversed(SPEEDS) if s < self.speed), SPEEDS[0])

    def snapshot(self) -> Snapshot:
        """The engine's state; while a seek is under way, the last one taken."""
        if not self._lock.acquire(blocking=False):
            if self._shown is None:
                with self._lock:
                    return self.snapshot()
            return self._shown
        try:
            if self._shown is None:
                self._shown = self.engine.snapshot()
            return self._shown
        finally:
            self._lock.release()

    def events_since(self, cursor: int) -> tuple[int, list[ClientEvent]]:
        """(events so far, the kept ones numbered `cursor` on); nothing new mid-seek."""
        if not self._lock.acquire(blocking=False):
            return cursor, []
        try:
            history = self.engine.history
            return history.total, history.since(cursor)
        finally:
            self._lock.release()
