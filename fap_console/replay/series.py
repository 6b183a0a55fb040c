"""The data behind a plot: per servo, what was commanded, echoed and read back, over time;
who had control when; where the errors and the link's gaps were. Taken from one replay
of the capture, streamed, so the values are the client's own conclusions (a read reply
is the servo's whose read it answered).

Each series is reduced to what an image `columns` wide can show as it is read: per
column of time its first, lowest, highest and last point (drawn, that is the same
picture as every point), so a plot's memory does not grow with the capture. Every
control change is kept; errors are kept one per column.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from ..capture.records import BadLine, CaptureRecord, TimeBack, is_closing
from ..client.scheduler import Origin
from ..config import ConsoleConfig
from ..events import ClientEvent, ControlChanged, LinkChanged, Problem, Traffic
from ..protocol import (
    SERVO_COUNT,
    FastReadReply,
    FastWrite,
    FastWriteEcho,
    ReadInReply,
    Request,
    ServoEcho,
    SetServo,
)
from ..state import Control, LinkState
from .engine import ReplayEngine, is_trouble
from .source import CaptureSource

COMMANDING = (Origin.WRITE, Origin.FAILSAFE, Origin.EXPLICIT)
"""Frames that command a value; a probe only re-sends one the board holds."""

COLUMNS = 1000
"""Columns of time a plot is reduced to (a 10-inch figure at 100 dpi)."""

_POINT = tuple[float, int]


class Series:
    """Points (seconds from the start, value) reduced to per-column first, low, high and
    last as they come; the columns widen (two merged into one) as the capture grows."""

    def __init__(self, columns: int = COLUMNS, width: float = 0.001) -> None:
        self.columns = columns
        self.width = width
        """Seconds of time a column holds."""
        self._cells: dict[int, list[_POINT]] = {}
        self.count = 0
        """Points added (before the reduction)."""

    def add(self, t: float, v: int) -> None:
        self.count += 1
        key = int(t // self.width)
        cell = self._cells.get(key)
        if cell is None:
            self._cells[key] = [(t, v), (t, v), (t, v), (t, v)]
            if len(self._cells) > 2 * self.columns:
                self._widen()
            return
        cell[3] = (t, v)
        if v < cell[1][1]:
            cell[1] = (t, v)
        if v > cell[2][1]:
            cell[2] = (t, v)

    def _widen(self) -> None:
        while len(self._cells) > 2 * self.columns:
            self.width *= 2
            merged: dict[int, list[_POINT]] = {}
            for key in sorted(self._cells):
                cell = self._cells[key]
                into = merged.get(key // 2)
                if into is None:
                    merged[key // 2] = cell
                    continue
                into[3] = cell[3]
                if cell[1][1] < into[1][1]:
                    into[1] = cell[1]
                if cell[2][1] > into[2][1]:
                    into[2] = cell[2]
            self._cells = merged

    def points(self) -> list[_POINT]:
        """The kept points in time order (each at most once)."""
        out: list[_POINT] = []
        for key in sorted(self._cells):
            for p in sorted(set(self._cells[key])):
                out.append(p)
        return out

    @property
    def t(self) -> list[float]:
        return [p[0] for p in self.points()]

    @property
    def v(self) -> list[int]:
        return [p[1] for p in self.points()]


@dataclass
class ServoSeries:
    number: int
    name: str
    commanded: Series = field(default_factory=Series)
    echoed: Series = field(default_factory=Series)
    readback: Series = field(default_factory=Series)


@dataclass(frozen=True)
class Band:
    start: float
    end: float
    control: Control


@dataclass
class PlotData:
    path: str
    port: str
    start: float
    """Unix time of the first record; the series count seconds from it."""
    seconds: float
    servos: list[ServoSeries]
    bands: list[Band]
    errors: list[tuple[float, str]]
    gaps: list[tuple[float, float]] = field(default_factory=list)
    """(from, to) seconds the link was down: no line is drawn across them."""
    bad: Counter[str] = field(default_factory=Counter)
    """Lines skipped, by why."""
    backs: int = 0
    """Records stamped before the record above them."""
    first_back: int | None = None


class _Collect:
    """Takes the engine's events and sent frames as the capture plays."""

    def __init__(self, servos: list[ServoSeries], start: float) -> None:
        self.servos = servos
        self.start = start
        self.control, self.since = Control.UNKNOWN, 0.0
        self.bands: list[Band] = []
        self.errors: dict[int, tuple[float, str]] = {}
        self.error_width = 0.001
        self.gaps: list[tuple[float, float]] = []
        self.down_since: float | None = None
        self.read_reply = False

    def event(self, ev: ClientEvent) -> None:
        t = ev.t - self.start
        if isinstance(ev, Traffic):
            if ev.dir != "rx":
                return
            frame = ev.frame
            if isinstance(frame, ServoEcho):
                self.servos[frame.servo - 1].echoed.add(t, frame.value)
            elif isinstance(frame, FastWriteEcho):
                for i, v in enumerate(frame.values):
                    self.servos[i].echoed.add(t, v)
            elif isinstance(frame, ReadInReply | FastReadReply):
                self.read_reply = True
        elif isinstance(ev, ControlChanged):
            if t > self.since:
                self.bands.append(Band(self.since, t, self.control))
            self.control, self.since = ev.new, t
        elif isinstance(ev, Problem) and is_trouble(ev):
            self._error(t, ev.message)
        elif isinstance(ev, LinkChanged):
            if ev.state is LinkState.DISCONNECTED and self.down_since is None:
                self.down_since = t
            elif ev.state is LinkState.CONNECTED and self.down_since is not None:
                self.gaps.append((self.down_since, t))
                self.down_since = None

    def _error(self, t: float, message: str) -> None:
        key = int(t // self.error_width)
        self.errors.setdefault(key, (t, message))
        if len(self.errors) > 2 * COLUMNS:
            self.error_width *= 2
            merged: dict[int, tuple[float, str]] = {}
            for k in sorted(self.errors):
                merged.setdefault(k // 2, self.errors[k])
            self.errors = merged

    def sent(self, t: float, origin: Origin, frame: Request | None) -> None:
        if origin not in COMMANDING:
            return
        t -= self.start
        if isinstance(frame, SetServo):
            self.servos[frame.servo - 1].commanded.add(t, frame.value)
        elif isinstance(frame, FastWrite):
            for i, v in enumerate(frame.values):
                self.servos[i].commanded.add(t, v)


def plot_data(source: CaptureSource, config: ConsoleConfig) -> PlotData:
    """Replay `source` once, streamed, sampling every servo value as the console learnt it."""
    servos = [ServoSeries(i + 1, config.servos[i].name) for i in range(SERVO_COUNT)]
    start = source.start
    collect = _Collect(servos, start)
    engine = ReplayEngine(
        config, capture_path=os.fspath(source.path), sink=collect.event, on_sent=collect.sent
    )
    seen = [t for t, _ in engine.readbacks()]
    bad: Counter[str] = Counter()
    backs, first_back = 0, None
    last = start
    for item in source.lines(final=True):
        if isinstance(item, CaptureRecord):
            if is_closing(item):
                break
            engine.feed_one(item)
            last = item.t
            if collect.read_reply:
                collect.read_reply = False
                for i, (t, value) in enumerate(engine.readbacks()):
                    if t != seen[i] and value is not None:
                        seen[i] = t
                        servos[i].readback.add(t - start, value)
        elif isinstance(item, BadLine):
            if not (item.cut_off and item.looks_like_record):
                bad[item.why] += 1
        elif isinstance(item, TimeBack):
            backs += 1
            first_back = first_back or item.number
    end = last - start
    if collect.down_since is not None and end > collect.down_since:
        collect.gaps.append((collect.down_since, end))  # down to the capture's end
    bands = collect.bands
    if end > collect.since or not bands:
        bands.append(Band(collect.since, max(end, collect.since), collect.control))
    errors = [collect.errors[k] for k in sorted(collect.errors)]
    port = engine.port.split("?", 1)[0]
    return PlotData(
        str(Path(source.path)), port, start, end, servos, bands, errors, collect.gaps, bad,
        backs, first_back,
    )  # fmt: skip
