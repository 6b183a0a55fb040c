"""Faulty boards and wiring, for the pre-flight check's FAIL paths (not wire faults: see faults.py).

- `stuck_switch`: the safety pilot's switch never takes over (the board stays AUTO);
- `swap` (A, B): sticks A and B are wired to each other's inputs;
- `short_stick` N: stick N never reaches its ends (its travel is SHORT_TRAVEL);
- `jitter_stick` N: stick N never rests (it jitters JITTER either way);
- `bad_echo` N: servo N's echo carries another value than the one it was sent.
- `mix` (A, B): stick A is mixed into channel B (half its deflection from centre), as a
  transmitter mix or a cross-wired receiver does: B moves with A, in step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from fap_console.protocol import SERVO_COUNT

from .sticks import check_rc

SHORT_TRAVEL = (60, 190)
"""Where a short stick's travel ends: about half of 0-255."""
JITTER = 6
"""How far a jittering stick wanders either side of where it is held."""
MIX_SHARE = 0.5
"""How much of the mixed stick's deflection from centre its partner channel takes."""
DEFECT_NAMES = ("stuck_switch", "swap", "short_stick", "jitter_stick", "bad_echo", "mix")


@dataclass
class Defects:
    stuck_switch: bool = False
    swap: tuple[int, int] | None = None
    short_stick: int = 0
    jitter_stick: int = 0
    bad_echo: int = 0
    mix: tuple[int, int] | None = None

    def inputs(self, sticks: tuple[int, ...], now: float) -> tuple[int, int, int, int]:
        """What the board reads from the receiver, given where the sticks are at `now`."""
        values = list(sticks)
        if self.short_stick:
            i = self.short_stick - 1
            low, high = SHORT_TRAVEL
            values[i] = round(low + (high - low) * values[i] / 255)
        if self.jitter_stick:
            i = self.jitter_stick - 1
            # Deterministic noise (two incommensurate tones): the same for the same time.
            wobble = math.sin(2 * math.pi * 23.0 * now) + math.sin(2 * math.pi * 37.3 * now)
            values[i] = max(0, min(255, values[i] + round(JITTER * wobble / 2)))
        if self.mix is not None:
            a, b = self.mix[0] - 1, self.mix[1] - 1
            values[b] = max(0, min(255, round(values[b] + MIX_SHARE * (values[a] - 128))))
        if self.swap is not None:
            a, b = self.swap[0] - 1, self.swap[1] - 1
            values[a], values[b] = values[b], values[a]
        return check_rc(values)

    def echo(self, servo: int, value: int) -> int:
        """The value the echo of `servo` at `value` carries."""
        return value ^ 0x01 if servo == self.bad_echo else value

    def describe(self) -> str:
        parts = []
        if self.stuck_switch:
            parts.append("stuck_switch")
        if self.swap is not None:
            parts.append(f"swap={self.swap[0]}:{self.swap[1]}")
        if self.mix is not None:
            parts.append(f"mix={self.mix[0]}:{self.mix[1]}")
        for name in ("short_stick", "jitter_stick", "bad_echo"):
            if getattr(self, name):
                parts.append(f"{name}={getattr(self, name)}")
        return ",".join(parts) or "none"


def parse_channel(name: str, text: str) -> int:
    """A channel 1-4 (0 or off: none)."""
    t = text.strip().lower()
    if t in ("0", "off"):
        return 0
    if t.isdigit() and t.isascii() and 1 <= int(t) <= SERVO_COUNT:
        return int(t)
    raise ValueError(f"{name}: expected a channel 1-{SERVO_COUNT} (or off), got {text!r}")


def parse_swap(text: str, name: str = "swap") -> tuple[int, int] | None:
    """Two different channels "A:B" (off: none)."""
    if text.strip().lower() in ("off", "0"):
        return None
    a, sep, b = text.partition(":")
    try:
        pair = (parse_channel(name, a), parse_channel(name, b))
    except ValueError:
        pair = (0, 0)
    if not sep or 0 in pair or pair[0] == pair[1]:
        raise ValueError(
            f"{name}: expected two different channels A:B (1-{SERVO_COUNT}), got {text!r}"
        )
    return pair


def parse_flag(name: str, text: str) -> bool:
    t = text.strip().lower()
    if t in ("1", "on", "yes", "true", ""):
        return True
    if t in ("0", "off", "no", "false"):
        return False
    raise ValueError(f"{name}: expected 1 or 0 (on or off), got {text!r}")


def apply_defect(defects: Defects, name: str, text: str) -> None:
    """Set defect `name` from its text; ValueError (one line naming it) on a bad value."""
    if name == "stuck_switch":
        defects.stuck_switch = parse_flag(name, text)
    elif name == "swap":
        defects.swap = parse_swap(text)
    elif name == "mix":
        defects.mix = parse_swap(text, "mix")
    elif name in ("short_stick", "jitter_stick", "bad_echo"):
        setattr(defects, name, parse_channel(name, text))
    else:
        raise ValueError(f"unknown defect {name!r} (choose from {', '.join(DEFECT_NAMES)})")
