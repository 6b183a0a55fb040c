"""One capture in a line: when, which port, how long, frames, errors, times armed."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from ..config import ConsoleConfig
from ..events import ArmChanged
from ..state import ArmState
from .engine import ReplayEngine, is_trouble
from .source import CaptureSource, NotACapture

_NAME = re.compile(r"^\d{8}-\d{6}-\d+-(?P<port>.+)-\d+$")
"""The default capture name: STAMP-PORTSLUG-PID (capture.default_capture_path)."""


@dataclass(frozen=True)
class Summary:
    path: Path
    start: float | None
    """Unix time of the first record; None for an empty or unreadable file."""
    port: str
    seconds: float
    frames: int
    errors: int
    """Errors on the wire and link losses (not the console's refusals, not a clean close)."""
    armed: int
    """Times the console was armed."""
    closed: bool
    """The file ends with its closing record (False: killed, full disk, still written)."""
    problem: str | None = None
    """Why the file is listed but holds no session: "empty", "not a capture file"."""

    def as_json(self) -> dict[str, object]:
        return {
            "path": str(self.path),
            "start": self.start,
            "port": self.port,
            "seconds": round(self.seconds, 3),
            "frames": self.frames,
            "errors": self.errors,
            "armed": self.armed,
            "closed": self.closed,
            "problem": self.problem,
        }


def port_from_name(path: Path) -> str:
    """The port as the file name keeps it (slugged), for captures with no link note."""
    match = _NAME.match(path.stem)
    return match.group("port") if match else "?"


def summarize(path: Path, config: ConsoleConfig | None = None) -> Summary:
    """Replay the whole file (the counts are the console's own); never raises for a bad file."""
    try:
        source = CaptureSource.open(path)
    except NotACapture as e:
        why = "not a capture file" if "not a capture" in str(e) else str(e)
        return Summary(path, None, port_from_name(path), 0.0, 0, 0, 0, False, why)
    if not source.records:
        return Summary(path, None, port_from_name(path), 0.0, 0, 0, 0, source.closed, "empty")
    engine = ReplayEngine(config or ConsoleConfig(), capture_path=str(path))
    engine.feed(source.records)
    snap = engine.snapshot()
    counters = snap.counters
    errors = sum(1 for ev in engine.events if is_trouble(ev))
    armed, state = 0, ArmState.DISARMED
    for ev in engine.events:
        if isinstance(ev, ArmChanged) and ev.state is not state:
            state = ev.state
            armed += state is ArmState.ARMED
    start = source.records[0].t
    return Summary(
        path,
        start,
        engine.port.split("?", 1)[0] or port_from_name(path),
        source.records[-1].t - start,
        counters.tx_frames + counters.rx_frames,
        errors,
        armed,
        source.closed,
    )
