"""The safety pilot's sticks: a slow deterministic drift, or values fixed with `rc`."""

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


class Sticks:
    """Where the safety pilot's sticks are: drifting by default, or held at `rc` values."""

    def __init__(self, rc: tuple[int, ...] | None = None) -> None:
        self.fixed: tuple[int, int, int, int] | None = None
        self.set(rc)

    def set(self, rc: tuple[int, ...] | list[int] | None) -> None:
        """Hold the sticks at `rc`, or let them drift again with None."""
        self.fixed = None if rc is None else check_rc(rc)

    def at(self, t: float) -> tuple[int, int, int, int]:
        """Stick values at time `t`."""
        return self.fixed if self.fixed is not None else drift(t)
