"""The data behind a plot: per servo, what was commanded, echoed and read back, over time;
who had control when; where the errors were. Taken from a replay, so the values are the
client's own conclusions (a read reply is the servo's whose read it answered)."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..config import ConsoleConfig
from ..events import ControlChanged, Problem, Traffic
from ..protocol import SERVO_COUNT, FastWrite, FastWriteEcho, ServoEcho, SetServo
from ..scheduler import Origin
from ..state import Control
from .engine import ReplayEngine, is_trouble
from .source import CaptureSource

COMMANDING = (Origin.WRITE, Origin.FAILSAFE, Origin.EXPLICIT)
"""Frames that command a value; a probe only re-sends one the board holds."""


@dataclass
class Series:
    t: list[float] = field(default_factory=list)
    """Seconds from the capture's start."""
    v: list[int] = field(default_factory=list)

    def add(self, t: float, v: int) -> None:
        self.t.append(t)
        self.v.append(v)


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


def plot_data(source: CaptureSource, config: ConsoleConfig) -> PlotData:
    """Replay `source` once, sampling every servo value as the console learnt it."""
    servos = [ServoSeries(i + 1, config.servos[i].name) for i in range(SERVO_COUNT)]
    start = source.records[0].t if source.records else 0.0
    engine = ReplayEngine(config, capture_path=str(source.path))
    seen_reads = [t for t, _ in engine.readbacks()]
    done_events = 0
    for record in source.records:
        engine.feed([record])
        for i, (t, value) in enumerate(engine.readbacks()):
            if t != seen_reads[i] and value is not None:
                seen_reads[i] = t
                servos[i].readback.add(t - start, value)
        for ev in engine.events[done_events:]:
            if isinstance(ev, Traffic) and ev.dir == "rx":
                if isinstance(ev.frame, ServoEcho):
                    servos[ev.frame.servo - 1].echoed.add(ev.t - start, ev.frame.value)
                elif isinstance(ev.frame, FastWriteEcho):
                    for i, v in enumerate(ev.frame.values):
                        servos[i].echoed.add(ev.t - start, v)
        done_events = len(engine.events)
    for t, origin, frame in engine.sent:
        if origin not in COMMANDING:
            continue
        if isinstance(frame, SetServo):
            servos[frame.servo - 1].commanded.add(t - start, frame.value)
        elif isinstance(frame, FastWrite):
            for i, v in enumerate(frame.values):
                servos[i].commanded.add(t - start, v)
    end = source.records[-1].t - start if source.records else 0.0
    bands, errors = [], []
    control, since = Control.UNKNOWN, 0.0
    for ev in engine.events:
        if isinstance(ev, ControlChanged):
            if ev.t - start > since:
                bands.append(Band(since, ev.t - start, control))
            control, since = ev.new, ev.t - start
        elif isinstance(ev, Problem) and is_trouble(ev):
            errors.append((ev.t - start, ev.message))
    if end > since or not bands:
        bands.append(Band(since, max(end, since), control))
    port = engine.port.split("?", 1)[0]
    return PlotData(str(source.path), port, start, end, servos, bands, errors)
