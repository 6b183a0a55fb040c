"""The link thread's side of a BoardClient: each call runs the core under the client's lock.

Futures the core answered are settled after the lock is released (`settle`).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import LossKind

if TYPE_CHECKING:
    from .facade import BoardClient


class LinkSide:
    """The link thread's side: every call runs the core under the client's lock."""

    def __init__(self, client: BoardClient) -> None:
        self._client = client

    def link_up(self) -> None:
        c = self._client
        with c._lock:
            c._core.link_up(c._clock(), c._wall())
            c._changed()

    def link_down(self, detail: str, kind: LossKind) -> None:
        c = self._client
        if c._reconnect and not c._closed:
            detail += "; retrying"
        with c._lock:
            c._core.link_down(detail, c._clock(), c._wall(), kind)
            c._changed()
        c.settle()

    def service(self) -> bytes:
        c = self._client
        with c._lock:
            seq = c._core.seq
            out = c._core.service(c._clock(), c._wall())
            if c._core.seq != seq:
                c._changed()
        c.settle()
        return out

    def sent(self, data: bytes) -> None:
        c = self._client
        with c._lock:
            wall = c._wall()
            c._record("tx", data, wall)
            c._core.sent(data, c._clock(), wall)
            c._changed()

    def received(self, data: bytes) -> None:
        c = self._client
        with c._lock:
            wall = c._wall()
            c._record("rx", data, wall)
            c._core.received(data, c._clock(), wall)
            c._changed()
        c.settle()
