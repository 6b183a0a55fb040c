"""The link thread's side of a BoardClient: each call runs the core under the client's lock.

Built from the parts it needs (the lock, the core, the clocks, the capture's
recorder, the client's change signal and its settling of futures), so it reads
nothing of the facade's own. Futures the core answered are settled after the
lock is released (`settle`).
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from ..errors import LossKind
from .core import ClientCore

DRAINS = 4
"""Reads of the bytes waiting at most before a service judges and sends."""


@dataclass(frozen=True)
class LinkSide:
    """The link thread's side (a `link.LinkHandler`): every call runs the core under `lock`."""

    lock: threading.RLock
    core: ClientCore
    clock: Callable[[], float]
    wall: Callable[[], float]
    record: Callable[[Literal["tx", "rx"], bytes, float, float | None], None]
    """Writes bytes to the capture (under the lock, before the core hears of them), with
    received bytes the time deadlines were judged before them if one passed since
    (`ClientCore.judged_before`), else None."""
    changed: Callable[[], None]
    """Wakes whoever waits on the client's state (under the lock)."""
    settle: Callable[[], None]
    """Settles the futures the core answered (outside the lock)."""
    retrying: Callable[[], bool]
    """The link will reopen the port (reconnect on, the client not closed)."""

    def link_up(self) -> None:
        with self.lock:
            self.core.link_up(self.clock(), self.wall())
            self.changed()

    def link_down(self, detail: str, kind: LossKind) -> None:
        if self.retrying():
            detail += "; retrying"
        with self.lock:
            self.core.link_down(detail, self.clock(), self.wall(), kind)
            self.changed()
        self.settle()

    def service(self, waiting: Callable[[], bytes]) -> bytes:
        with self.lock:
            # The bytes at the port by `now` came in time for any deadline judged by `now`,
            # so they go first: a link thread descheduled past a deadline just after a
            # reply's first byte judged the rest, waiting all along, as too late (a corrupted
            # reply, then garbage and an unmatched one). Fed, the clock is read again, so
            # the time the core judges and sends by is one with nothing waiting (a stall
            # while feeding would shorten the next request's wait); a line that never falls
            # quiet is still served.
            for _ in range(DRAINS):
                now, wall = self.clock(), self.wall()
                early = waiting()
                if not early:
                    break
                self._feed(early, now, wall)
            seq = self.core.seq
            out = self.core.service(now, wall)
            if self.core.seq != seq:
                self.changed()
        self.settle()
        return out

    def next_read(self) -> tuple[float, int]:
        """Seconds the link thread may wait before the next `service`, and the bytes to
        read at once (`ClientCore.next_service`, `ClientCore.rx_wanted`)."""
        with self.lock:
            core = self.core
            return core.next_service(self.clock()), core.rx_wanted

    def sent(self, data: bytes) -> None:
        with self.lock:
            # Both clocks read together, before the capture's write: the record's time is
            # the one the core acts on, or a replay orders a reply and a deadline otherwise
            # (a slow write on a loaded machine put a reply 'before' the deadline it missed).
            now, wall = self.clock(), self.wall()
            self.record("tx", data, wall, None)
            self.core.sent(data, now, wall)
            self.changed()

    def received(self, data: bytes) -> None:
        with self.lock:
            self._feed(data, self.clock(), self.wall())
        self.settle()

    def _feed(self, data: bytes, now: float, wall: float) -> None:
        """Bytes read at `now`: to the capture, then to the core (a capture's record says
        when deadlines were judged before them if one passed since, for a replay)."""
        self.record("rx", data, wall, self.core.judged_before(now))
        self.core.received(data, now, wall)
        self.changed()
