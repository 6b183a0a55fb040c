"""The latency advisor: round trips well over the wire's time, explained once.

An FTDI adapter's default 16 ms latency timer holds back every reply, so a
round trip takes ~23 ms where the wire needs 6.6 ms. The client feeds each
matched round trip of a request that was alone on the wire (its reply waited
for nothing else) with its frame sizes; when the excess over the wire has
stayed above EXCESS for SAMPLES replies in a row, `add` returns the one line
that says so, with the numbers and the fix, and never again for this client.
Sans-I/O: the round trips are arguments.
"""

from __future__ import annotations

from collections import deque

TURNAROUND = 0.0004
"""Seconds the board takes between a request's last byte and its reply's first."""

EXCESS = 0.005
"""Seconds over the wire that every one of SAMPLES round trips must exceed."""

SAMPLES = 10
"""Replies in a row whose round trips are all over the wire by more than EXCESS."""


def usb_device(port: str) -> str:
    """The usb-serial device name to show in the advice: the port's own if it is a
    /dev/ttyUSBn path, else ttyUSB0 as the example."""
    name = port.rstrip("/").rsplit("/", 1)[-1]
    return name if name.startswith("ttyUSB") and name[6:].isdigit() else "ttyUSB0"


def wire_time(request: int, reply: int, baud: int) -> float:
    """Seconds the wire alone needs for a request and its reply (8N1: 10 bits a byte)."""
    return (request + reply) * 10 / baud + TURNAROUND


def advice(rtt: float, over: float, device: str = "ttyUSB0") -> str:
    path = f"/sys/bus/usb-serial/devices/{device}/latency_timer"
    return (
        f"round trips {rtt * 1000:.0f} ms, {over * 1000:.0f} ms over the wire: "
        f"a USB adapter's latency timer? On Linux: cat {path}; "
        f"echo 1 | sudo tee {path} (sweep --window 4 hides it)"
    )


class LatencyAdvisor:
    """Watches round trips against the wire; see the module docstring."""

    def __init__(self, baud: int, device: str = "ttyUSB0") -> None:
        self.baud = baud
        self.device = device
        self.note: str | None = None
        """The line, once said."""
        self._over: deque[tuple[float, float]] = deque(maxlen=SAMPLES)

    def add(self, rtt: float, request: int, reply: int) -> str | None:
        """One round trip; the advice the first time the excess has stayed high, else None."""
        if self.note is not None or self.baud <= 0:
            return None  # said already, or an unpaced link with no wire time to compare
        over = rtt - wire_time(request, reply, self.baud)
        if over <= EXCESS:
            self._over.clear()
            return None
        self._over.append((rtt, over))
        if len(self._over) < SAMPLES:
            return None
        rtts = sorted(r for r, _ in self._over)
        overs = sorted(o for _, o in self._over)
        self.note = advice(rtts[len(rtts) // 2], overs[len(overs) // 2], self.device)
        return self.note
