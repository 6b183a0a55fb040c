"""The player: a virtual clock over a capture, with play, pause, speed, seek and marks.

Seeking forward plays on; seeking back replays from the start (the client's logic
only runs forward). Measured on this machine: 81,000 records (about half an hour at
the default poll rate) open in 1.0 s, seek to the end in 0.7 s, back to the middle
in 0.3 s; longer sessions would want checkpoints.
"""

from __future__ import annotations

import bisect
import math
import os
from dataclasses import dataclass
from typing import Literal

from ..capture import CaptureRecord
from ..config import ConsoleConfig
from ..events import ArmChanged, ControlChanged
from ..state import ArmState, Snapshot
from .engine import ReplayEngine, is_trouble
from .source import CaptureSource

SPEEDS = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0)
"""The speeds `faster` and `slower` step through."""

MarkKind = Literal["error", "control", "arm"]


@dataclass(frozen=True)
class Mark:
    t: float
    kind: MarkKind
    text: str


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
    """ "90", "1:30", "0:01:30.5": seconds from the capture's start; ValueError otherwise."""
    parts = text.strip().split(":")
    try:
        if not 1 <= len(parts) <= 3 or any(not p.strip() for p in parts):
            raise ValueError
        seconds = 0.0
        for p in parts:
            seconds = seconds * 60 + float(p)
    except ValueError:
        raise ValueError(
            f"bad time {text!r}: give seconds from the start, or M:SS, H:MM:SS"
        ) from None
    if not math.isfinite(seconds) or seconds < 0:
        raise ValueError(f"bad time {text!r}: it must be 0 or more seconds from the start")
    return seconds


class Player:
    """Where the replay is, how fast it goes, and the engine that shows that moment."""

    def __init__(self, source: CaptureSource, config: ConsoleConfig) -> None:
        self.source = source
        self.config = config
        self.scout = self._engine()
        """Plays every record as soon as it is read: the marks and the end come from it."""
        self.marks: list[Mark] = []
        self._scouted = 0
        self._armed = ArmState.DISARMED
        self._take(source.records)
        self.engine = self._engine()
        self.position = self.start
        self.speed = 1.0
        self.playing = False
        self.epoch = 0
        """Grows whenever the engine is rebuilt (a seek back): a view starts its log again."""
        self.seek(self.start)

    def _engine(self) -> ReplayEngine:
        return ReplayEngine(self.config, capture_path=os.fspath(self.source.path))

    @property
    def start(self) -> float:
        records = self.source.records
        return records[0].t if records else 0.0

    @property
    def end(self) -> float:
        return max(self.scout.now, self.start)

    @property
    def closed(self) -> bool:
        return self.source.closed

    def _take(self, records: list[CaptureRecord]) -> None:
        self.scout.feed(records)
        if self.source.closed and not self.scout.ended:
            self.scout.close()
        for ev in self.scout.events[self._scouted :]:
            if is_trouble(ev):
                self.marks.append(Mark(ev.t, "error", ev.message))
            elif isinstance(ev, ControlChanged):
                self.marks.append(Mark(ev.t, "control", ev.new.value))
            elif isinstance(ev, ArmChanged) and ev.state is not self._armed:
                self._armed = ev.state
                self.marks.append(Mark(ev.t, "arm", ev.state.value))
        self._scouted = len(self.scout.events)

    def refresh(self) -> int:
        """Read what the file gained since; the number of new records."""
        new = self.source.poll()
        self._take(new)
        return len(new)

    # -- the clock ----------------------------------------------------------------------
    def seek(self, t: float) -> None:
        """Show the moment `t` (capture time, clamped to the capture)."""
        t = min(max(t, self.start), self.end)
        engine = self.engine
        if t < engine.now:
            self.engine = engine = self._engine()
            self.epoch += 1
        records = self.source.records
        stop = bisect.bisect_right(records, t, lo=engine.fed, key=lambda r: r.t)
        engine.feed(records[engine.fed : stop])
        if stop == len(records) and self.source.closed and not engine.ended:
            engine.close()
        engine.advance(t)
        self.position = t

    def seek_offset(self, seconds: float) -> None:
        """`--at`: seconds from the start."""
        self.seek(self.start + seconds)

    def tick(self, dt: float) -> None:
        """`dt` real seconds went by: move on at the speed, and stop at the end."""
        if not self.playing:
            return
        target = self.position + dt * self.speed
        if target >= self.end and self.closed:
            self.playing = False
        self.seek(target)

    def step(self, seconds: float) -> None:
        self.seek(self.position + seconds)

    def jump(self, kind: MarkKind | tuple[MarkKind, ...], forward: bool) -> Mark | None:
        """Go to the next (or previous) mark of `kind`; None (and stay) if there is none."""
        kinds = (kind,) if isinstance(kind, str) else kind
        eps = 1e-6
        if forward:
            found = next(
                (m for m in self.marks if m.kind in kinds and m.t > self.position + eps), None
            )
        else:
            found = next(
                (m for m in reversed(self.marks) if m.kind in kinds and m.t < self.position - eps),
                None,
            )
        if found is not None:
            self.seek(found.t)
        return found

    def faster(self) -> None:
        self.speed = next((s for s in SPEEDS if s > self.speed), SPEEDS[-1])

    def slower(self) -> None:
        self.speed = next((s for s in reversed(SPEEDS) if s < self.speed), SPEEDS[0])

    def snapshot(self) -> Snapshot:
        return self.engine.snapshot()
