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

from ..link.ports.listing import latency_timer_path, usb_serial_name

TURNAROUND = 0.0004
"""Seconds the board takes between a request's last byte and its reply's first."""

EXCESS = 0.005
"""Seconds over the wire that every one of SAMPLES round trips must exceed."""

SAMPLES = 10
"""Replies in a row whose round trips are all over the wire by more than EXCESS."""


def usb_device(port: str) -> str | None:
    """The Linux usb-serial device (ttyUSBn) behind `port`, following its links (a
    /dev/serial/by-id name, an alias), or None when it is none: a pty, a socket://
    or fapemu:// URL, a CDC-ACM ttyACMn. Only a usb-serial device has a latency timer."""
    return usb_serial_name(port)


def wire_time(request: int, reply: int, baud: int) -> float:
    """Seconds the wire alone needs for a request and its reply (8N1: 10 bits a byte)."""
    return (request + reply) * 10 / baud + TURNAROUND


def advice(rtt: float, over: float, device: str | None = "ttyUSB0") -> str:
    """The line that explains slow round trips; it names `device`'s latency timer file, or,
    with no usb-serial device, says the timer is not the cause."""
    said = f"round trips {rtt * 1000:.0f} ms, {over * 1000:.0f} ms over the wire"
    if device is None:
        return (
            f"{said}; the port is no USB serial device, so no latency timer holds the "
            "replies: a slow board, or a slow link in between (sweep --window 4 hides it)"
        )
    path = latency_timer_path(device)
    return (
        f"{said}: a USB adapter's latency timer? On Linux: cat {path}; "
        f"echo 1 | sudo tee {path} (sweep --window 4 hides it)"
    )


class LatencyAdvisor:
    """Watches round trips against the wire; see the module docstring."""

    def __init__(self, baud: int, device: str | None = "ttyUSB0") -> None:
        """`device`: the usb-serial device to name in the advice (`usb_device(port)`),
        None when the port is no USB serial device."""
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
