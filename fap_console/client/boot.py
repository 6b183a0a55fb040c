"""The boot wait and the latency advisor, as one part the client core owns (`Boot`).

After every open, nothing but failsafe frames goes out until the board has
answered a harmless read (`bootwait.py`: when to read, how long to wait); a
board that never answers within the window gets the NO RESPONSE path with a
hint. Every matched round trip of a request alone on the wire feeds the
latency advisor (`latency.py`), whose one line goes to the log as SLOW.

The part decides and returns values (the link state to show, a note, a frame);
the core acts on them, so only the core sets the link state.
"""

from __future__ import annotations

from .. import bootwait
from ..bootwait import BootWait
from ..latency import LatencyAdvisor, usb_device
from ..protocol import ErrorReply, FastRead, Reply
from ..scheduler import Origin, Outgoing
from ..state import LinkState
from .matching import Pending, reply_length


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
        return False, bootwait.missed(self._wait.window)

    def probe(self, now: float, line_free: bool) -> Outgoing | None:
        """The next boot read, when one is due and the line is free."""
        if not line_free or not self._wait.probe_due(now):
            return None
        self._wait.probed(now)
        frame = FastRead()  # harmless: it moves nothing, in any mode
        return Outgoing(Origin.BOOT, frame, frame.encode(), timeout=bootwait.PROBE_TIMEOUT)

    @staticmethod
    def unanswered(link: LinkState) -> tuple[LinkState, str] | None:
        """A boot read got no answer: from the first one on, the user is told why we wait."""
        return (LinkState.WAITING, bootwait.WAITING) if link is LinkState.CONNECTING else None

    def hint(self) -> str:
        """What a timeout adds while the board has not answered since the port opened."""
        return "; " + bootwait.missed(self._wait.window) if self._wait.missed else ""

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
