"""`MirrorCore`: the client's core driven by a capture instead of a port (for replay).

A mirror is never armed and never asked for frames: the replay engine puts every
recorded frame on its wire as it was sent, feeds it every received byte, and lets
deadlines expire at their time. These few public methods are all it needs of the
core, so the core's private names stay the core's own; `checkpoint` and `restore`
let a replay jump to a moment without playing everything before it.
"""

from __future__ import annotations

import pickle
import zlib
from collections.abc import Callable

from ..errors import LossKind
from ..events import ClientEvent
from ..scheduler import Outgoing
from ..state import ErrorKind
from .core import ClientCore
from .matching import Pending


class MirrorCore(ClientCore):
    """A ClientCore a capture drives (see the module docstring)."""

    def expire_until(self, t: float, strict: bool = True) -> None:
        """Expire the deadlines before `t` (`strict` False: at `t` too), each at its time."""
        while self.in_flight:
            deadline = self.in_flight[0].deadline
            if deadline > t or (strict and deadline == t):
                return
            self._expire(deadline, deadline)

    def put_on_wire(self, out: Outgoing, t: float) -> None:
        """`out` was sent at `t`: into the window with the deadline the live client gave
        it; its traffic event comes with the next `sent` call."""
        deadline = t + self.auto_timeout(out, ahead=len(self.in_flight))
        self.in_flight.append(Pending(out, t, deadline, alone=not self.in_flight))
        self._unsent.append(out)

    def noted_problem(self, wall: float, kind: ErrorKind, message: str) -> None:
        """A problem the capture noted (the console's refusals, its own trouble)."""
        self._problem(wall, kind, message)

    def closed_down(self, t: float) -> None:
        """The link went down because the console closed it: not a link loss."""
        had = self.errors.get(ErrorKind.DISCONNECT, 0)
        self.link_down(LossKind.CLOSED.value, t, t, LossKind.CLOSED)
        if self.errors.get(ErrorKind.DISCONNECT, 0) > had:
            self.errors[ErrorKind.DISCONNECT] = had
            if not had:
                del self.errors[ErrorKind.DISCONNECT]

    def readback_times(self) -> list[float]:
        """When each servo's read-back was last read."""
        return list(self._readback_at)

    # -- checkpoints ----------------------------------------------------------------------
    def checkpoint(self) -> bytes:
        """Everything this core holds, as bytes (its event callback left out); compressed,
        a quarter the size for a tenth of a millisecond (an hour holds thousands)."""
        emit, self._emit = self._emit, _nowhere
        try:
            return zlib.compress(pickle.dumps(self, pickle.HIGHEST_PROTOCOL), 1)
        finally:
            self._emit = emit

    @staticmethod
    def restore(state: bytes, emit: Callable[[ClientEvent], None]) -> MirrorCore:
        """The core a `checkpoint` was taken of, emitting to `emit` from now on."""
        core = pickle.loads(zlib.decompress(state))  # noqa: S301 - this program's own bytes
        if not isinstance(core, MirrorCore):
            raise TypeError("not a mirror core's checkpoint")
        core._emit = emit
        return core


def _nowhere(event: ClientEvent) -> None:
    """A checkpoint's stand-in for the event callback (a module function: it pickles)."""
