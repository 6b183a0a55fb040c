"""Argument types for the command line: each turns bad input into a one-line reason."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from .. import display_text, typed_numbers
from ..protocol import SERVO_COUNT

NUMBERS_HELP = typed_numbers.NUMBERS_HELP


def _decimal(text: str, what: str, span: str) -> int:
    try:
        return typed_numbers.decimal(text, what, span)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def servo_number(text: str) -> int:
    """A servo as the user numbers them: 1-4, in decimal."""
    span = f"1-{SERVO_COUNT}"
    n = _decimal(text, "servo", span)
    if not 1 <= n <= SERVO_COUNT:
        raise argparse.ArgumentTypeError(f"servo must be {span}, got {text}")
    return n


def servo_value(text: str) -> int:
    """A servo value: 0-255 in decimal, or 0x00-0xFF in hex (the console's `=` box takes the
    same, through the same parser)."""
    try:
        return typed_numbers.servo_value(text)
    except ValueError as e:
        raise argparse.ArgumentTypeError(str(e)) from None


def at_least(low: int, what: str, high: int | None = None) -> Callable[[str], int]:
    """A decimal integer >= low (and <= high when given)."""
    span = f"{low}-{high}" if high is not None else f">= {low}"

    def parse(text: str) -> int:
        n = _decimal(text, what, span)
        if n < low or (high is not None and n > high):
            raise argparse.ArgumentTypeError(f"{what} must be {span}, got {text}")
        return n

    parse.__name__ = what  # argparse names the type in some messages
    return parse


def window(high: int) -> Callable[[str], int | None]:
    """`auto` (None: the window follows the echoes) or a fixed 1-`high` frames in flight."""
    fixed = at_least(1, "window", high)

    def parse(text: str) -> int | None:
        if text.strip().lower() == "auto":
            return None
        try:
            return fixed(text)
        except argparse.ArgumentTypeError:
            raise argparse.ArgumentTypeError(
                f"window must be auto or 1-{high}, got {text}"
            ) from None

    parse.__name__ = "window"
    return parse


def seconds(text: str) -> float:
    """A positive, finite duration in seconds."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of seconds, got {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a positive number of seconds, got {text}")
    return value


def port_url(text: str) -> str:
    """A device path or pyserial URL, as text the screen can show; the CLI checks the
    URL itself before a command opens it (`ports.url_problem`)."""
    if not text.strip():
        raise argparse.ArgumentTypeError(
            "must be a device path or URL, e.g. /dev/ttyUSB0 or fapemu://"
        )
    why = display_text.problem(text.strip())
    if why is not None:
        raise argparse.ArgumentTypeError(
            f"must be plain text, no control characters: {text!r} {why}"
        )
    return text.strip()


def _zero_or_seconds(text: str, most: float, number: str, zero: str) -> float:
    """`text` as 0 or seconds up to `most`; `number` and `zero` say what 0 means in each
    of the two messages ("0: no wait" / "no wait", "0 turns it off" / "off")."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be a number of seconds ({number}), got {text!r}"
        ) from None
    if not math.isfinite(value) or not 0 <= value <= most:
        raise argparse.ArgumentTypeError(
            f"must be 0 ({zero}) or up to {most:g} seconds, got {text}"
        )
    return value


def boot_seconds(text: str) -> float:
    """The boot wait: 0 (no wait) or a number of seconds, at most a minute."""
    from ..config import MAX_BOOT_WAIT

    return _zero_or_seconds(text, MAX_BOOT_WAIT, "0: no wait", "no wait")


def deadman_seconds(text: str) -> float:
    """The dead-man's timeout: 0 (off) or a positive number of seconds, at most a day."""
    from ..config import MAX_DEADMAN

    return _zero_or_seconds(text, MAX_DEADMAN, "0 turns it off", "off")
