"""Is it really a board? Loopback detection and the wire's own speed limit, for honest results.

A `loop://` port (or a TX-RX jumper) sends back every byte, so every servo
command "verifies": its echo is the command itself. A board answers a fast
read (0x06) with its servo values whatever the request's three don't-care
bytes were; a loopback answers with those bytes. Two probes with different
don't-care bytes cannot both come back unchanged from a board.

Measured rates are compared with what the wire allows at its baud: a rate
above it cannot come from a board on that wire.
"""

from __future__ import annotations

from typing import Any
from urllib.parse import parse_qsl, urlsplit

from ..config import ConsoleConfig
from ..errors import EchoMismatch, RequestTimeout
from ..protocol import Reply

PROBES = (bytes([0x06, 0x5A, 0xA5, 0x3C, 0xAA]), bytes([0x06, 0xA5, 0x5A, 0xC3, 0xAA]))
"""Fast reads whose don't-care bytes (0x06 $** $** $** per the spec) a board ignores."""

LOOPBACK_HINT = "is this a loopback (loop://, or TX wired to RX), not a board?"

EMULATOR_BAUD = 9600
"""What `fapemu://` paces at when its URL names no baud= (the emulator's default)."""

SUSPICIOUS = 1.05
"""A measured rate this far above the wire limit is not a timing wobble."""


def returned_request(sent: bytes, reply: Reply) -> bool:
    """Did the "reply" carry exactly the bytes that were sent? (A loopback's answer.)"""
    return reply.encode() == sent


def is_loopback(client: Any) -> bool:
    """True when the port sends back what it is sent, probed with two fast reads.

    A board costs one round trip (the first reply already differs); a silent
    or odd answer is left for the command itself to report.
    """
    for probe in PROBES:
        try:
            reply = client.request_raw(probe)
        except (RequestTimeout, EchoMismatch):
            return False
        if not returned_request(probe, reply):
            return False
    return True


def loopback_message(port: str) -> str:
    return f"{port} sends back exactly what it is sent: {LOOPBACK_HINT}"


def wire_baud(port: str, config: ConsoleConfig) -> tuple[int | None, str]:
    """The baud the bytes really cross the wire at, and how that is known.

    `fapemu://` paces itself at its URL's baud= (0 = unpaced: no limit can be
    known), whatever --baud says; every other port runs at the configured baud.
    """
    if port.lower().startswith("fapemu://"):
        options = dict(parse_qsl(urlsplit(port).query))
        text = options.get("baud")
        if text is None or not text.isdigit():
            return EMULATOR_BAUD, f"{EMULATOR_BAUD} baud (the emulator's default)"
        if int(text) == 0:
            return None, "the emulator at baud=0 is unpaced"
        return int(text), f"{int(text)} baud (the emulator's baud=)"
    return config.baud, f"{config.baud} baud"


def wire_limit(baud: int | None, window: int) -> float | None:
    """Frames/s the wire allows: 3 bytes out + 3 back stop-and-wait, else the sending wire."""
    if not baud:
        return None
    bytes_per_s = baud / 10  # 8N1: ten bits a byte
    return bytes_per_s / (6 if window == 1 else 3)


def too_fast(rate: float, limit: float | None) -> bool:
    return limit is not None and rate > limit * SUSPICIOUS
