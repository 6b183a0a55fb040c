"""The boot wait: after a port opens, a harmless read every 250 ms until the board answers.

Arduino-class boards reset when the port opens (DTR) and hear nothing for 1-2 s;
a command sent then is lost. So after every open the client sends a read
(0x06: it moves nothing) and holds everything but failsafe frames until one is
answered, for at most a boot window. Sans-I/O: `now` is always an argument.

The rule for failsafe frames (docs/safety.md): they are never held by the boot
wait. A STOP pressed meanwhile goes out at once (a deaf board loses it, and
the console owes it again); only the failsafe owed after a reconnect waits,
as it would be lost to a board that is still rebooting.
"""

from __future__ import annotations

import math

WAITING = "waiting for the board to answer (boards that reset when the port opens take 1-2 s)"
"""What the user sees while the console waits (stderr of a command, the link detail)."""

WAITING_BAR = "waiting for the board (boards that reset when the port opens take 1-2 s)"
"""The same on the mode bar, next to its WAITING badge: one line at 80 columns."""

RETRY = 0.25
"""Seconds between the boot wait's reads."""

PROBE_TIMEOUT = 0.2
"""Seconds one boot read waits for its reply; with the quiet guard after a
timeout the next read goes about RETRY later."""

DEFAULT_WINDOW = 3.0
"""Seconds the console waits for a first answer after opening (config `boot_wait`)."""


def missed(window: float) -> str:
    """The hint once the window passed without an answer (link detail, timeout errors)."""
    return (
        f"the board did not answer within {window:g} s of opening the port: "
        "it may still be rebooting, or it is not this board (wrong port or baud?)"
    )


class BootWait:
    """When to send the next boot read, and whether the window is over."""

    def __init__(self, window: float) -> None:
        self.window = window
        self.waiting = False
        """The port is open and no answer has come yet, within the window."""
        self.missed = False
        """The last window passed without an answer (until the board answers)."""
        self.probes = 0
        self._deadline = -math.inf
        self._next = -math.inf

    def start(self, now: float) -> bool:
        """The port just opened: True if the wait is on (window > 0)."""
        self.waiting = self.window > 0
        self.missed = False
        self.probes = 0
        self._deadline = now + self.window
        self._next = now
        return self.waiting

    def probe_due(self, now: float) -> bool:
        return self.waiting and now >= self._next and now < self._deadline

    def probed(self, now: float) -> None:
        self.probes += 1
        self._next = now + RETRY

    def answered(self) -> None:
        """The board answered something: it hears."""
        self.waiting = self.missed = False

    def expired(self, now: float) -> bool:
        """True once, when the window ends with no answer."""
        if self.waiting and now >= self._deadline:
            self.waiting = False
            self.missed = True
            return True
        return False

    def ended(self) -> None:
        """The link went down: no wait until the next open."""
        self.waiting = False
