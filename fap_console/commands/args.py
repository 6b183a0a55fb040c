"""Argument types for the command line: each turns bad input into a one-line reason."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from ..protocol import SERVO_COUNT


def _integer(text: str, what: str) -> int:
    for base in (10, 0):  # 128 and 010 in decimal; 0x80 and 0b10000000 by their prefix
        try:
            return int(text, base)
        except ValueError:
            continue
    raise argparse.ArgumentTypeError(f"{what} must be an integer, got {text!r}")


def servo_number(text: str) -> int:
    """A servo as the user numbers them: 1-4."""
    n = _integer(text, "servo")
    if not 1 <= n <= SERVO_COUNT:
        raise argparse.ArgumentTypeError(f"servo must be 1-{SERVO_COUNT}, got {text}")
    return n


def servo_value(text: str) -> int:
    """A servo value: 0-255 (decimal, or 0x.. hex)."""
    n = _integer(text, "value")
    if not 0 <= n <= 255:
        raise argparse.ArgumentTypeError(f"value must be 0-255, got {text}")
    return n


def at_least(low: int, what: str, high: int | None = None) -> Callable[[str], int]:
    """An integer >= low (and <= high when given)."""

    def parse(text: str) -> int:
        n = _integer(text, what)
        if n < low or (high is not None and n > high):
            span = f"{low}-{high}" if high is not None else f">= {low}"
            raise argparse.ArgumentTypeError(f"{what} must be {span}, got {text}")
        return n

    parse.__name__ = what  # argparse names the type in some messages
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
    """A device path or pyserial URL; only emptiness is caught here, the link judges the rest."""
    if not text.strip():
        raise argparse.ArgumentTypeError(
            "must be a device path or URL, e.g. /dev/ttyUSB0 or fapemu://"
        )
    return text.strip()
