"""Stick analysis, sans-I/O: read-back samples in, min / centre / max, jitter, wiring out."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from statistics import median

from .model import Limits

Sample = tuple[float, tuple[int, ...]]
"""(seconds on any monotonic clock, the four channels' read-back values)."""

MOVED = 32
"""A channel whose values spread this far has been moved (not jitter)."""
REST_SECONDS = 1.0
"""A stick rests once every channel has stayed within REST_BAND for this long."""
REST_BAND = 24


def spread(values: Sequence[int]) -> int:
    return max(values) - min(values) if values else 0


def rest_window(samples: Sequence[Sample], seconds: float = REST_SECONDS) -> list[Sample]:
    """The samples of the last `seconds`, from the last one read at or before their start
    (empty until the samples cover that long).

    Reads can stall (a loaded machine, a slow link): after a gap longer than `seconds`
    the last second alone may hold one read, which would look still while the stick was
    mid-travel. The read before the window starts makes the window span `seconds` of
    what was seen.
    """
    if not samples or samples[-1][0] - samples[0][0] < seconds:
        return []
    start = samples[-1][0] - seconds
    first = max(i for i, s in enumerate(samples) if s[0] <= start)
    return list(samples[first:])


def moved_channel(samples: Sequence[Sample]) -> int | None:
    """The channel (1-4) whose values spread furthest, if that is a movement at all."""
    if not samples:
        return None
    spreads = [spread([v[i] for _, v in samples]) for i in range(len(samples[0][1]))]
    best = max(range(len(spreads)), key=lambda i: spreads[i])
    return best + 1 if spreads[best] >= MOVED else None


def at_rest_after_travel(samples: Sequence[Sample]) -> bool:
    """True once a stick went well away from where it now rests, and every channel rests.

    (A stick may rest at an end, as a throttle does at 0; a pause of a second
    at the far end reads as its rest too, and then its travel is short.)
    """
    window = rest_window(samples)
    channel = moved_channel(samples)
    if not window or channel is None:
        return False
    if any(spread([v[i] for _, v in window]) > REST_BAND for i in range(len(window[0][1]))):
        return False
    i = channel - 1
    rest = median(v[i] for _, v in window)
    return max(abs(v[i] - rest) for _, v in samples) >= MOVED


def settled(samples: Sequence[Sample]) -> list[Sample]:
    """The reads of the rest window's second half: clear of the stick's last movement into
    it (only these: the read before it may be from that movement)."""
    if not rest_window(samples):
        return []
    start = samples[-1][0] - REST_SECONDS / 2
    return [s for s in samples if s[0] >= start]


@dataclass
class Channel:
    """One stick's measurement: what the report's table and JSON hold."""

    servo: int
    name: str
    min: int
    centre: int
    max: int
    jitter: int
    travel: float
    moved: int | None
    """The channel that moved most (1-4), None if none did."""
    coupled: list[int] = field(default_factory=list)
    """Other channels that moved with it."""
    first: str | None = None
    """Which way it went first: "high" or "low"."""
    reversed: bool | None = None
    """None when the person did not say which way they moved it."""
    problems: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.problems

    def as_json(self) -> dict[str, object]:
        return {
            "servo": self.servo,
            "name": self.name,
            "min": self.min,
            "centre": self.centre,
            "max": self.max,
            "jitter": self.jitter,
            "travel": round(self.travel, 3),
            "moved_channel": self.moved,
            "coupled": self.coupled,
            "first": self.first,
            "reversed": self.reversed,
            "result": "PASS" if self.passed else "FAIL",
            "problems": self.problems,
        }


def first_direction(values: Sequence[int]) -> str | None:
    """ "high" or "low": which way the values first left where they started.

    Half of MOVED from the start counts as leaving it, or less for a stick that
    rests near an end (a throttle at 0 can only go up, and not far from 250 up).
    """
    if not values:
        return None
    start = values[0]
    threshold = max(2.0, min(MOVED / 2, min(start, 255 - start) / 2))
    for v in values:
        if abs(v - start) >= threshold:
            return "high" if v > start else "low"
    return None


def analyse(
    servo: int,
    name: str,
    samples: Sequence[Sample],
    limits: Limits = Limits(),  # noqa: B008 - frozen
    *,
    said_high_first: bool | None = None,
    rested: bool = True,
) -> Channel:
    """Stick `servo` (1-4) was moved while `samples` were read; judge it against `limits`."""
    if not samples:
        return Channel(servo, name, 0, 0, 0, 0, 0.0, None, problems=["no read-back at all"])
    i = servo - 1
    values = [v[i] for _, v in samples]
    window = settled(samples) or list(samples[-1:])
    resting = [v[i] for _, v in window]
    moved = moved_channel(samples)
    ch = Channel(
        servo,
        name,
        min(values),
        round(median(resting)),
        max(values),
        spread(resting),
        spread(values) / 255,
        moved,
        first=first_direction(values),
    )
    others = [n for n in range(1, len(samples[0][1]) + 1) if n != servo]
    ch.coupled = [n for n in others if spread([v[n - 1] for _, v in samples]) > limits.coupling]
    if moved is None:
        ch.problems.append(f"no channel moved (largest spread under {MOVED})")
    elif moved != servo:
        ch.problems.append(f"stick {servo} moved channel {moved}: wiring swapped?")
    else:
        if ch.travel < limits.travel:
            ch.problems.append(
                f"travel {ch.min}-{ch.max} is {ch.travel:.0%} of 0-255 (needs {limits.travel:.0%})"
            )
        if ch.coupled:
            names = ", ".join(map(str, ch.coupled))
            ch.problems.append(f"channel {names} moved with it: cross-coupled or mixed")
        if said_high_first is not None and ch.first is not None:
            ch.reversed = (ch.first == "high") != said_high_first
            if ch.reversed:
                ch.problems.append("reversed: the read-back went the other way")
    if not rested:
        ch.problems.append("never came to rest (spread over the last second above 24)")
    elif ch.jitter > limits.jitter:
        ch.problems.append(f"jitter {ch.jitter} at rest (at most {limits.jitter})")
    return ch
