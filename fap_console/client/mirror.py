"""`MirrorCore`: the client's core driven by a capture instead of a port (for replay).

A mirror is never armed and never asked for frames: the replay engine puts every
recorded frame on its wire as it was sent, feeds it every received byte, and lets
deadlines expire at their time. It owns a `ClientCore` and drives it through the
core's public methods only (`put_on_wire`, `received`, `sent`, `expire`,
`link_up`, `link_down` ...); `checkpoint` and `restore` let a replay jump to a
moment without playing everything before it.
"""

from __future__ import annotations

import pickle
import zlib
from collections.abc import Callable

from ..config import ConsoleConfig
from ..errors import LossKind
from ..events import ClientEvent
from ..protocol import FastWrite, SetServo
from ..state import ErrorKind, LinkState, Snapshot
from .core import ClientCore
from .scheduler import Origin, Outgoing


class MirrorCore:
    """A ClientCore a capture drives (see the module docstring)."""

    def __init__(
        self,
        config: ConsoleConfig,
        emit: Callable[[ClientEvent], None],
        port: str = "",
        recorded_polling: bool = False,
    ) -> None:
        self._emit = emit
        self._core = ClientCore(config, self._relay, port, polling=recorded_polling)

    def _relay(self, event: ClientEvent) -> None:
        self._emit(event)

    # -- what the capture says happened ----------------------------------------------------
    def link_up(self, t: float) -> None:
        self._core.link_up(t, t)

    def link_down(self, detail: str, t: float, kind: LossKind = LossKind.LOST) -> None:
        """The link went down at `t`; `kind` says why, as the capture's note does."""
        self._core.link_down(detail, t, t, kind)

    def closed_down(self, t: float) -> None:
        """The link went down because the console closed it: not a link loss."""
        had = self._core.errors.get(ErrorKind.DISCONNECT, 0)
        self._core.link_down(LossKind.CLOSED.value, t, t, LossKind.CLOSED)
        if self._core.errors.get(ErrorKind.DISCONNECT, 0) > had:
            self._core.forget_close()

    def expire_until(self, t: float, strict: bool = True) -> None:
        """Expire the deadlines before `t` (`strict` False: at `t` too), each at its time."""
        core = self._core
        while core.in_flight:
            deadline = core.in_flight[0].deadline
            if deadline > t or (strict and deadline == t):
                return
            core.expire(deadline, deadline)

    def put_on_wire(self, out: Outgoing, t: float) -> None:
        """`out` was sent at `t` (with the deadline the live client gave it); a write
        commands its values as the live one did."""
        frame, user = out.frame, out.origin is Origin.WRITE
        if isinstance(frame, SetServo) and (user or out.origin is Origin.FAILSAFE):
            # A user's 0x00 to servos 1-3 says fast write was off; a failsafe frame nothing.
            self._core.commanded_by(frame, False if user and frame.servo <= 3 else None)
        elif isinstance(frame, FastWrite) and user:
            self._core.commanded_by(frame, True)
        self._core.put_on_wire(out, t)

    def sent(self, data: bytes, t: float) -> None:
        self._core.sent(data, t, t)

    def received(self, data: bytes, t: float) -> None:
        self._core.received(data, t, t)

    def noted_problem(self, wall: float, kind: ErrorKind, message: str) -> None:
        """A problem the capture noted (the console's refusals, its own trouble)."""
        self._core.noted_problem(wall, kind, message)

    def name_port(self, port: str) -> None:
        """The capture names the port (a capture's first link note)."""
        self._core.port = port

    def changed(self) -> None:
        """Something the engine shows changed (an arm note, the end): views repaint."""
        self._core.bump()

    def recorded_polling(self, on: bool, t: float) -> None:
        """The capture's console polled (or stopped: it closed)."""
        self._core.set_polling(on, t)

    # -- observation ----------------------------------------------------------------------
    def quiet(self, t: float, late: bool = True) -> bool:
        """No exchange under way at `t` (`ClientCore.quiet`)."""
        return self._core.quiet(t, late)

    @property
    def port(self) -> str:
        return self._core.port

    @property
    def link(self) -> LinkState:
        return self._core.link

    @property
    def readback(self) -> list[int | None]:
        return list(self._core.readback)

    def readback_times(self) -> list[float]:
        """When each servo's read-back was last read."""
        return list(self._core.readback_at)

    @property
    def tx_frames(self) -> int:
        return self._core.tx_frames

    @property
    def rx_frames(self) -> int:
        return self._core.rx_frames

    @property
    def errors(self) -> dict[ErrorKind, int]:
        return dict(self._core.errors)

    def snapshot(self, now: float, capture_path: str | None) -> Snapshot:
        return self._core.snapshot(now, capture_path)

    # -- checkpoints ----------------------------------------------------------------------
    def checkpoint(self) -> bytes:
        """Everything this mirror holds, as bytes (its event callback left out); compressed,
        a quarter the size for a tenth of a millisecond (an hour holds thousands)."""
        emit, self._emit = self._emit, _nowhere
        try:
            return zlib.compress(pickle.dumps(self, pickle.HIGHEST_PROTOCOL), 1)
        finally:
            self._emit = emit

    @staticmethod
    def restore(state: bytes, emit: Callable[[ClientEvent], None]) -> MirrorCore:
        """The mirror a `checkpoint` was taken of, emitting to `emit` from now on."""
        mirror = pickle.loads(zlib.decompress(state))  # noqa: S301 - this program's own bytes
        if not isinstance(mirror, MirrorCore):
            raise TypeError("not a mirror core's checkpoint")
        mirror.emit_to(emit)
        return mirror

    def emit_to(self, emit: Callable[[ClientEvent], None]) -> None:
        """Events go to `emit` from now on."""
        self._emit = emit


def _nowhere(event: ClientEvent) -> None:
    """A checkpoint's stand-in for the event callback (a module function: it pickles)."""
