"""The boot wait and the latency advisor, as the client core uses them.

After every open, nothing but failsafe frames goes out until the board has
answered a harmless read (`bootwait.py`: when to read, how long to wait); a
board that never answers within the window gets the NO RESPONSE path with a
hint. Every matched round trip of a request alone on the wire feeds the
latency advisor (`latency.py`), whose one line goes to the log as SLOW.
"""

from __future__ import annotations

from .. import bootwait
from ..protocol import ErrorReply, FastRead, Reply
from ..scheduler import Origin, Outgoing
from ..state import ErrorKind, LinkState
from .base import CoreBase
from .matching import Pending, reply_length


class BootRules(CoreBase):
    def _boot_start(self, now: float, wall: float) -> None:
        """The port just opened: wait for the board (CONNECTING), or not (CONNECTED)."""
        if self.boot.start(now):
            self._set_link(wall, LinkState.CONNECTING, "")
        else:
            self._set_link(wall, LinkState.CONNECTED, "")

    def _boot_waiting(self, now: float, wall: float) -> bool:
        """Still waiting for the board's first answer? At the window's end: NO RESPONSE."""
        if not self.boot.waiting:
            return False
        if not self.boot.expired(now):
            return True
        # The normal silent-board path from here: requests go out and time out.
        self._set_link(wall, LinkState.NO_RESPONSE, bootwait.missed(self.boot.window))
        return False

    def _boot_probe(self, now: float) -> Outgoing | None:
        """The next boot read, when one is due and the line is free."""
        if self.in_flight or self.matcher.guarding(now) or not self.boot.probe_due(now):
            return None
        self.boot.probed(now)
        frame = FastRead()  # harmless: it moves nothing, in any mode
        return Outgoing(Origin.BOOT, frame, frame.encode(), timeout=bootwait.PROBE_TIMEOUT)

    def _boot_unanswered(self, wall: float) -> None:
        """A boot read got no answer: from the first one on, the user is told why we wait."""
        if self.link is LinkState.CONNECTING:
            self._set_link(wall, LinkState.WAITING, bootwait.WAITING)

    def _boot_hint(self) -> str:
        """What a timeout adds while the board has not answered since the port opened."""
        return "; " + bootwait.missed(self.boot.window) if self.boot.missed else ""

    def _heard(self, p: Pending, reply: Reply, now: float, wall: float) -> bool:
        """A reply matched `p`: the boot wait is over; the round trip goes to the advisor.
        True if the link state was set here."""
        if p.alone and not isinstance(reply, ErrorReply):
            note = self.latency.add(now - p.sent_at, len(p.out.data), reply_length(p.out.frame))
            if note is not None:
                self._problem(wall, ErrorKind.SLOW, note)
        if self.boot.waiting or self.boot.missed:
            self.boot.answered()
            self._set_link(wall, LinkState.CONNECTED, "")
            return True
        return False
