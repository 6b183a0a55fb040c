"""The numbers a person types, on the command line or in the console's `=` box: one rule.

Decimal digits (a leading zero is still decimal: 010 is 10, and a leading `-`
where a number may be negative), and for servo values also hex written 0x80.
No `+`, no 0b/0o prefixes, no underscores, no non-ASCII digits: `int()` and
`float()` take `+10`, `1_0`, `0x_ff` and `٤٥`, and a typo should not move a servo.
Errors are ValueError with one line; the command line turns them into usage
errors, the console shows them under the box.
"""

from __future__ import annotations

import re

_DECIMAL = re.compile(r"-?[0-9]+", re.ASCII)
_HEX = re.compile(r"0[xX][0-9a-fA-F]+", re.ASCII)
_ANGLE = re.compile(r"(-?[0-9]+(?:\.[0-9]+)?)\s*(?:°|deg|d)", re.ASCII | re.IGNORECASE)

NUMBERS_HELP = (
    "Numbers are decimal (a leading zero is still decimal: 010 is 10); servo values "
    "may also be written in hex as 0x00-0xFF."
)


def decimal(text: str, what: str, span: str) -> int:
    """`text` as a decimal integer; ValueError "WHAT must be a decimal number SPAN"."""
    t = text.strip()
    if not _DECIMAL.fullmatch(t):
        raise ValueError(f"{what} must be a decimal number {span}, got {text!r}")
    return int(t, 10)


def servo_value(text: str, *, or_also: str = "") -> int:
    """A servo value: 0-255 in decimal, or 0x00-0xFF in hex.

    `or_also` names another form the caller accepts (the console's "an angle like
    45°"), so the message lists every form that would have done.
    """
    t = text.strip()
    if _HEX.fullmatch(t):
        n = int(t, 16)
    elif _DECIMAL.fullmatch(t):
        n = int(t, 10)
    else:
        forms = (
            f"0-255 (decimal), 0x00-0xFF (hex) or {or_also}"
            if or_also
            else "0-255 (decimal) or 0x00-0xFF (hex)"
        )
        raise ValueError(f"value must be {forms}, got {text!r}")
    if not 0 <= n <= 255:
        raise ValueError(f"value must be 0-255, got {t}")
    return n


def angle(text: str) -> float | None:
    """The degrees in an angle written `45°`, `45deg`, `45d` or `-12.5 °`; None if `text`
    is not written as an angle at all (it may still be a value)."""
    match = _ANGLE.fullmatch(text.strip())
    return float(match.group(1)) if match else None
