"""The safety pilot's sticks: a slow deterministic drift, values fixed with `rc`, or moved one
at a time by the person's hands (`stick N VALUE`, `stick N sweep`)."""

from __future__ import annotations

import math

from fap_console.protocol import SERVO_COUNT

# Different periods per servo so the four read-backs never move in lockstep; all
# slow enough (>= 7 s) that a human watching the console sees a gentle sweep.
_PERIODS = (7.0, 11.0, 13.0, 17.0)
_PHASES = (0.0, 1.3, 2.6, 3.9)
_CENTRE = 127.5
_SWING = 100.0


def drift(t: float) -> tuple[int, int, int, int]:
    """Stick values at time `t` (seconds): smooth sines, the same for the same `t`."""
    a, b, c, d = (
        round(_CENTRE + _SWING * math.sin(2 * math.pi * t / period + phase))
        for period, phase in zip(_PERIODS, _PHASES, strict=True)
    )
    return (a, b, c, d)


def check_rc(values: tuple[int, ...] | list[int]) -> tuple[int, int, int, int]:
    """`values` as four stick values 0-255, or ValueError saying what is wrong."""
    if len(values) != SERVO_COUNT:
        raise ValueError(f"rc: expected {SERVO_COUNT} values, got {len(values)}")
    for v in values:
        if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v <= 255:
            raise ValueError(f"rc: values must be whole numbers 0-255, got {v!r}")
    a, b, c, d = values
    return (a, b, c, d)


SWEEP_SECONDS = 2.4
"""How long `stick N sweep` takes: from where the stick rests to 255, down to 0, and back."""

SWEEP_DWELL = 0.4
"""Seconds of the sweep the hand holds the stick at each end (255, then 0), as a person
does to feel the stop: a reader sampling more often than this sees the ends exactly,
however its samples fall on the way there."""


def sweep_value(
    rest: int,
    elapsed: float,
    seconds: float = SWEEP_SECONDS,
    dwell: float = SWEEP_DWELL,
    end: int | None = None,
) -> int:
    """A stick swept rest -> 255 -> 0 -> rest (or `end`, where the hand lets it go) at an even
    speed, held `dwell` s at each end, `elapsed` s after the sweep started (`seconds` in all)."""
    end = rest if end is None else end
    moves = ((rest, 255), (255, 0), (0, end))
    total = sum(abs(b - a) for a, b in moves) or 1
    speed = total / max(seconds - 2 * dwell, 1e-9)  # counts a second while moving
    t = max(0.0, elapsed)
    for n, (a, b) in enumerate(moves):
        leg = abs(b - a) / speed
        if t <= leg:
            return round(a + (b - a) * (t / leg if leg else 1.0))
        t -= leg
        if n < 2:  # the hold at 255, then at 0
            if t <= dwell:
                return b
            t -= dwell
    return end


class Sticks:
    """Where the safety pilot's sticks are: drifting by default, or held at `rc` values;
    a stick the person moves (`move`, `sweep`) holds the others where they were."""

    def __init__(self, rc: tuple[int, ...] | None = None) -> None:
        self.fixed: tuple[int, int, int, int] | None = None
        self._sweeps: dict[int, tuple[float, int, int]] = {}
        """Channel index -> (when its sweep started, where it started, where it ends)."""
        self.set(rc)

    def set(self, rc: tuple[int, ...] | list[int] | None) -> None:
        """Hold the sticks at `rc`, or let them drift again with None."""
        self.fixed = None if rc is None else check_rc(rc)
        self._sweeps.clear()

    def _hold(self, now: float) -> list[int]:
        # The person takes the sticks: a drifting set stops where it is.
        held = list(self.at(now))
        self._sweeps = {i: s for i, s in self._sweeps.items() if now - s[0] < SWEEP_SECONDS}
        return held

    def rest(self, now: float) -> None:
        """The person's hands near the sticks: drifting ones stop where they are at `now`
        (held or moving ones go on as they were)."""
        if self.fixed is None:
            self.fixed = check_rc(self._hold(now))

    def move(self, channel: int, value: int, now: float) -> None:
        """Stick `channel` (1-4) to `value` at `now`; the others stay where they are."""
        held = self._hold(now)
        held[_index(channel)] = check_rc([value] * SERVO_COUNT)[0]
        self._sweeps.pop(_index(channel), None)
        self.fixed = check_rc(held)
        self._hold_sweeping(now)

    def sweep(self, channel: int, now: float, end: int | None = None) -> None:
        """Stick `channel` (1-4) through its full travel from `now`, and back to where it was
        (or to `end`: where its spring, or the pilot's hand, leaves it)."""
        held = self._hold(now)
        i = _index(channel)
        self.fixed = check_rc(held)
        self._sweeps[i] = (now, held[i], held[i] if end is None else check_rc([end] * 4)[0])
        self._hold_sweeping(now)

    def _hold_sweeping(self, now: float) -> None:
        # A sweep still under way keeps going (where it ends is in `fixed` already).
        for i, (start, rest, end) in list(self._sweeps.items()):
            assert self.fixed is not None
            values = list(self.fixed)
            values[i] = end
            self.fixed = check_rc(values)
            self._sweeps[i] = (start, rest, end)

    def at(self, t: float) -> tuple[int, int, int, int]:
        """Stick values at time `t`."""
        if self.fixed is None:
            return drift(t)
        if not self._sweeps:
            return self.fixed
        values = list(self.fixed)
        for i, (start, rest, end) in self._sweeps.items():
            values[i] = sweep_value(rest, t - start, end=end)
        return check_rc(values)


def _index(channel: int) -> int:
    if isinstance(channel, bool) or not isinstance(channel, int) or not 1 <= channel <= SERVO_COUNT:
        raise ValueError(f"stick: expected a channel 1-{SERVO_COUNT}, got {channel!r}")
    return channel - 1
