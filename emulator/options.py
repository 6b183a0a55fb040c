"""Board options as text (URL query, command line, control lines): parsers and `BoardConfig`.

Every parser raises `OptionError` (a ValueError) with a one-line message that
names the option, so each front end can show it as is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from urllib.parse import parse_qsl

from fap_console.protocol import SERVO_COUNT, ServoRange

from .defects import DEFECT_NAMES, Defects, apply_defect
from .faults import ALL, FAULT_NAMES, MAX_SECONDS, check_fault
from .firmware import Mode
from .sticks import check_rc

DEFAULT_BAUD = 9600
DEFAULT_TURNAROUND = 0.0003
MAX_BAUD = 4_000_000
MAX_DEGREES = 360.0
"""Bound on a permitted angle's ends: beyond a full turn is surely a typo."""


class OptionError(ValueError):
    """A bad option value; the message names the option."""


@dataclass
class BoardConfig:
    """Options for a board; None means "not given" (keep the default or current value)."""

    mode: Mode | None = None
    baud: int | None = None
    rc: tuple[int, int, int, int] | None = None
    rc_given: bool = False
    """True when `rc` was given (so a given "drift", None, differs from "not given")."""
    turnaround: float | None = None
    ranges: tuple[ServoRange, ...] | None = None
    """Each servo's permitted angle in degrees (default 20-80 each)."""
    faults: dict[str, int | float] = field(default_factory=dict)
    boot: float | None = None
    """Seconds the board is deaf after each open (it reboots, as an Arduino does on DTR)."""
    defects: Defects | None = None
    """A faulty board or wiring (see defects.py); None: none given."""


MAX_BOOT_MS = 60_000


def parse_boot_ms(text: str) -> float:
    """Boot time in whole milliseconds ("1500"), as seconds."""
    ms = _whole("boot", text)
    if ms > MAX_BOOT_MS:
        raise OptionError(f"boot: at most {MAX_BOOT_MS} ms, got {ms}")
    return ms / 1000


def parse_mode(text: str) -> Mode:
    try:
        return Mode(text.strip().lower())
    except ValueError:
        raise OptionError(f"mode: expected auto or manual, got {text!r}") from None


def _whole(name: str, text: str) -> int:
    t = text.strip()
    if not t.isdigit() or not t.isascii():
        raise OptionError(f"{name}: expected a whole number >= 0, got {text!r}")
    return int(t)


def parse_baud(text: str) -> int:
    baud = _whole("baud", text)
    if baud > MAX_BAUD:
        raise OptionError(f"baud: at most {MAX_BAUD}, got {baud}")
    return baud


def parse_seconds(name: str, text: str) -> float:
    """Seconds ("0.016s") or milliseconds ("16ms"); a bare number only for 0.

    A bare "16" is refused rather than read as 16 s: written for a USB adapter's
    16 ms latency timer, it would make every reply a quarter of a minute late.
    """
    t = text.strip().lower()
    scale: float | None = None
    if t.endswith("ms"):
        t, scale = t[:-2], 0.001
    elif t.endswith("s"):
        t, scale = t[:-1], 1.0
    try:
        value = float(t.strip()) * (scale or 1.0)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or not 0 <= value <= MAX_SECONDS:
        raise OptionError(
            f"{name}: expected seconds 0-{MAX_SECONDS:g}s or milliseconds (16ms), got {text!r}"
        )
    if scale is None and value != 0:
        raise OptionError(
            f"{name}: a time needs its unit: {t}ms or {t}s, got {text!r} (only 0 goes bare)"
        )
    return value


def parse_rc(text: str) -> tuple[int, int, int, int] | None:
    """Four stick values from "V1,V2,V3,V4" (spaces around commas allowed); None for "drift"."""
    if text.strip().lower() == "drift":
        return None
    try:
        values = [_whole("rc", p) for p in text.split(",")]
    except OptionError:
        raise OptionError(f"rc: expected V1,V2,V3,V4 (each 0-255) or drift, got {text!r}") from None
    try:
        return check_rc(values)
    except ValueError as e:
        # check_rc says what is wrong ("got 3"); add which text it was, not a second "got".
        raise OptionError(f"{e} in {text!r}") from None


def parse_ranges(text: str) -> tuple[ServoRange, ...]:
    """Four permitted angles "LOW:HIGH,LOW:HIGH,LOW:HIGH,LOW:HIGH" in degrees, servos 1-4."""
    parts = text.split(",")
    if len(parts) != SERVO_COUNT:
        raise OptionError(
            f"ranges: expected {SERVO_COUNT} LOW:HIGH ranges, got {len(parts)} in {text!r}"
        )
    return tuple(_range(part.strip()) for part in parts)


def _range(text: str) -> ServoRange:
    low, sep, high = text.partition(":")
    try:
        ends = (float(low), float(high))
    except ValueError:
        ends = (math.nan, math.nan)
    if not sep or not all(math.isfinite(d) and abs(d) <= MAX_DEGREES for d in ends):
        raise OptionError(f"ranges: expected LOW:HIGH degrees, got {text!r}")
    if ends[0] == ends[1]:  # LOW above HIGH is a reversed servo
        raise OptionError(f"ranges: expected two different ends, got {text!r}")
    return ServoRange(*ends)


def parse_fault(name: str, text: str) -> int | float:
    """A fault value: counts for drop/corrupt/garbage (drop also "all"), seconds for the rest."""
    if name not in FAULT_NAMES:
        raise OptionError(f"unknown fault {name!r} (choose from {', '.join(FAULT_NAMES)})")
    t = text.strip().lower()
    if t == "off":
        return 0
    if name == "drop" and t == "all":
        return ALL
    if name in ("split", "latency"):
        return parse_seconds(name, text)
    value = _whole(name, text)
    try:
        return check_fault(name, value)
    except ValueError as e:
        raise OptionError(str(e)) from None


def parse_query(query: str) -> BoardConfig:
    """A `fapemu://` query string ("mode=manual&baud=0&drop=all") as a BoardConfig."""
    config = BoardConfig()
    if not query:
        return config
    seen: set[str] = set()
    for key, value in parse_qsl(query, keep_blank_values=True, strict_parsing=False):
        if key in seen:
            raise OptionError(f"{key}: given twice")
        seen.add(key)
        apply_option(config, key, value)
    return config


OPTION_NAMES = ("mode", "baud", "rc", "turnaround", "ranges", "boot", *FAULT_NAMES, *DEFECT_NAMES)


def apply_option(config: BoardConfig, key: str, value: str) -> None:
    """Parse option `key` = `value` into `config`."""
    if key == "mode":
        config.mode = parse_mode(value)
    elif key == "baud":
        config.baud = parse_baud(value)
    elif key == "rc":
        config.rc = parse_rc(value)
        config.rc_given = True
    elif key == "turnaround":
        config.turnaround = parse_seconds("turnaround", value)
    elif key == "ranges":
        config.ranges = parse_ranges(value)
    elif key == "boot":
        config.boot = parse_boot_ms(value)
    elif key in FAULT_NAMES:
        config.faults[key] = parse_fault(key, value)
    elif key in DEFECT_NAMES:
        if config.defects is None:
            config.defects = Defects()
        try:
            apply_defect(config.defects, key, value)
        except ValueError as e:
            raise OptionError(str(e)) from None
    else:
        raise OptionError(f"unknown option {key!r} (choose from {', '.join(OPTION_NAMES)})")
