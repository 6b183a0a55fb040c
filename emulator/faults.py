"""Fault injection on the board's line: drop, corrupt, garbage, split, latency (replies), noise
(requests)."""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields
from enum import Enum

FAULT_NAMES = ("drop", "corrupt", "garbage", "split", "latency", "noise")
"""Every fault, as named in URL options, CLI options and control lines."""

GARBAGE = bytes([0x3C, 0x99, 0x5A, 0xC3, 0x7E])
"""Bytes inserted before replies: none can start a reply frame (0x00-0x06, 0xFF)."""

ALL = 1
"""`drop` value for "every reply" (drop every 1st = a hung board)."""

MAX_SECONDS = 60.0
"""Upper bound for split/latency: anything longer is surely a typo."""


@dataclass
class Faults:
    """Which faults are on. Zero means off for each."""

    drop: int = 0
    """Drop every Nth reply; 1 (ALL) drops them all, a hung board."""
    corrupt: int = 0
    """Corrupt the checksum of every Nth reply that is sent."""
    garbage: int = 0
    """Send this many garbage bytes before every reply."""
    split: float = 0.0
    """Seconds of silence between the bytes of a reply."""
    latency: float = 0.0
    """Extra seconds before a reply starts."""
    noise: int = 0
    """The next this many servo commands reach the board damaged (a noisy line): each is
    answered 0xFD and changes nothing. Counts down; 0 when they have all come."""

    def describe(self) -> str:
        """One line, e.g. "drop=all garbage=2", or "none"."""
        parts = [f"{name}={format_fault(name, value)}" for name, value in self.items() if value]
        return " ".join(parts) if parts else "none"

    def items(self) -> list[tuple[str, int | float]]:
        return [(f.name, getattr(self, f.name)) for f in fields(self)]


def format_fault(name: str, value: int | float) -> str:
    """A fault value as a control line or URL would spell it."""
    if name == "drop" and value == ALL:
        return "all"
    if value == 0:
        return "off"
    if name in ("split", "latency"):  # times carry their unit: a bare number is refused
        return f"{value * 1000:g}ms" if value < 1 else f"{value:g}s"
    return f"{value:g}" if isinstance(value, float) else str(value)


def check_fault(name: str, value: object) -> int | float:
    """Validate `value` for fault `name` (numbers; "all"/"off" strings are the parser's job)."""
    if name not in FAULT_NAMES:
        raise ValueError(f"unknown fault {name!r} (choose from {', '.join(FAULT_NAMES)})")
    if name in ("drop", "corrupt", "garbage", "noise"):
        if not isinstance(value, int) or isinstance(value, bool) or value < 0:
            raise ValueError(f"{name}: expected a whole number >= 0, got {value!r}")
        if name == "garbage" and value > 1000:
            raise ValueError(f"garbage: at most 1000 bytes, got {value}")
        return value
    if (
        not isinstance(value, int | float)
        or isinstance(value, bool)
        or not math.isfinite(value)
        or not 0 <= value <= MAX_SECONDS
    ):
        raise ValueError(f"{name}: expected seconds 0-{MAX_SECONDS:g}, got {value!r}")
    return float(value)


class Once(Enum):
    """What happens to one of the next replies (`FaultInjector.next_replies`)."""

    DROP = "drop"
    CORRUPT = "corrupt"
    """Its checksum damaged on the way back (the board did what it was asked)."""
    GENERAL = "general"
    """Answered FF FF AA instead (what the board did is not said)."""
    LATE = "late"
    """Sent after an extra delay."""


class FaultInjector:
    """Applies `Faults` to each reply frame in turn; counts what it did."""

    def __init__(self, faults: Faults | None = None) -> None:
        self.faults = faults if faults is not None else Faults()
        self._replies = 0
        self._sent = 0
        self._once: deque[tuple[Once, float]] = deque()
        self.counters = {"dropped": 0, "corrupted": 0, "damaged": 0}

    def next_replies(self, what: Once, n: int, delay: float = 0.0) -> None:
        """The next `n` replies get `what` (LATE: `delay` seconds later), before any
        other fault; for tests that script a line's trouble reply by reply."""
        self._once.extend([(what, delay)] * n)

    @property
    def pending(self) -> int:
        """Replies still to get a `next_replies` fault."""
        return len(self._once)

    def set(self, name: str, value: int | float) -> None:
        """Turn fault `name` to `value`; "every Nth" counts restart from here."""
        setattr(self.faults, name, check_fault(name, value))
        if name == "drop":
            self._replies = 0
        elif name == "corrupt":
            self._sent = 0

    def clear(self) -> None:
        """All faults off."""
        self.faults = Faults()
        self._replies = self._sent = 0
        self._once.clear()

    def damaged(self) -> bool:
        """Does the servo command arriving now come damaged (`noise`)? Counts it down."""
        if self.faults.noise <= 0:
            return False
        self.faults.noise -= 1
        self.counters["damaged"] += 1
        return True

    def apply(self, frame: bytes) -> tuple[bytes | None, float]:
        """The bytes to put on the wire for `frame` (None: nothing) and the extra seconds
        before they start."""
        if self._once:
            what, delay = self._once.popleft()
            if what is Once.DROP:
                self.counters["dropped"] += 1
                return None, 0.0
            if what is Once.CORRUPT:
                # Flipping every bit of the checksum guarantees it no longer matches.
                self.counters["corrupted"] += 1
                return frame[:-1] + bytes([frame[-1] ^ 0xFF]), 0.0
            if what is Once.GENERAL:
                return bytes([0xFF, 0xFF, frame[-1]]), 0.0
            return frame, delay
        return self._apply(frame), 0.0

    def _apply(self, frame: bytes) -> bytes | None:
        f = self.faults
        self._replies += 1
        if f.drop and self._replies % f.drop == 0:
            self.counters["dropped"] += 1
            return None
        self._sent += 1
        if f.corrupt and self._sent % f.corrupt == 0:
            # Flipping every bit of the checksum guarantees it no longer matches.
            frame = frame[:-1] + bytes([frame[-1] ^ 0xFF])
            self.counters["corrupted"] += 1
        if f.garbage:
            reps = -(-f.garbage // len(GARBAGE))
            frame = (GARBAGE * reps)[: f.garbage] + frame
        return frame
