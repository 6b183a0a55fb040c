"""The boot wait: after a port opens, a harmless read every 250 ms until the board answers.

Arduino-class boards reset when the port opens (DTR) and hear nothing for 1-2 s;
a command sent then is lost. So after every open the client sends a read
(0x06: it moves nothing) and holds everything but failsafe frames until one is
answered, for at most a boot window. Sans-I/O: `now` is always an argument.

The rule for failsafe frames (docs/safety.md): they are never held by the boot
wait. A STOP pressed meanwhile goes out at once (a deaf board loses it, and
the console owes it again); only the failsafe owed after a reconnect waits,
as it would be lost to a board that is still rebooting.

`Boot` is the part the client core owns: the wait above and the latency advisor
(latency.py: round trips against the wire's time, said once as SLOW when far
over); its methods decide and return values (the link state to show, a note, a
frame) and the core acts on them, so only the core sets the link state.
"""

from __future__ import annotations

import math

from ..protocol import ErrorReply, FastRead, Reply
from ..state import LinkState
from .latency import LatencyAdvisor, usb_device
from .matching import Pending, reply_length
from .scheduler import Origin, Outgoing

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


class Boot:
    """The wait for a first answer after each open, and the round trips' advisor."""

    def __init__(self, window: float, baud: int, port: str) -> None:
        self._wait = BootWait(window)
        self._latency = LatencyAdvisor(baud, usb_device(port))

    @property
    def waiting(self) -> bool:
        """The port is open and the board has not answered yet, within the window."""
        return self._wait.waiting

    def opened(self, now: float) -> LinkState:
        """The port just opened: CONNECTING while it waits for the board, else CONNECTED."""
        return LinkState.CONNECTING if self._wait.start(now) else LinkState.CONNECTED

    def ended(self) -> None:
        """The link went down: no wait until the next open."""
        self._wait.ended()

    def still_waiting(self, now: float) -> tuple[bool, str | None]:
        """Still waiting for the board's first answer? And, once, when the window ends
        with none: the NO RESPONSE detail (from there the normal silent-board path)."""
        if not self._wait.waiting:
            return False, None
        if not self._wait.expired(now):
            return True, None
        return False, missed(self._wait.window)

    def probe(self, now: float, line_free: bool) -> Outgoing | None:
        """The next boot read, when one is due and the line is free."""
        if not line_free or not self._wait.probe_due(now):
            return None
        self._wait.probed(now)
        frame = FastRead()  # harmless: it moves nothing, in any mode
        return Outgoing(Origin.BOOT, frame, frame.encode(), timeout=PROBE_TIMEOUT)

    @staticmethod
    def unanswered(link: LinkState) -> tuple[LinkState, str] | None:
        """A boot read got no answer: from the first one on, the user is told why we wait."""
        return (LinkState.WAITING, WAITING) if link is LinkState.CONNECTING else None

    def hint(self) -> str:
        """What a timeout adds while the board has not answered since the port opened."""
        return "; " + missed(self._wait.window) if self._wait.missed else ""

    def heard(self, p: Pending, reply: Reply, now: float) -> tuple[str | None, bool]:
        """A reply matched `p`: the latency advisor's line if it has one now, and True if
        this answer ended the boot wait (the link is CONNECTED)."""
        note = None
        if p.alone and not isinstance(reply, ErrorReply):
            note = self._latency.add(now - p.sent_at, len(p.out.data), reply_length(p.out.frame))
        if self._wait.waiting or self._wait.missed:
            self._wait.answered()
            return note, True
        return note, False
