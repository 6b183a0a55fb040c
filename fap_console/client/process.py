"""Process-level safety nets: close every live client at exit, and on SIGTERM / SIGHUP."""

from __future__ import annotations

import atexit
import contextlib
import signal
import weakref
from collections.abc import Iterable
from types import FrameType
from typing import TYPE_CHECKING

from ..errors import FapError

if TYPE_CHECKING:
    from .facade import BoardClient

_live_clients: set[BoardClient] = set()
"""Started, not yet closed clients (held until close, so the link thread's client stays alive)."""


def started(client: BoardClient) -> None:
    """`client` is live: it is closed at exit if nobody closes it before."""
    _live_clients.add(client)


def closed(client: object) -> None:
    """`client` is closed: nothing left to do for it at exit."""
    _live_clients.discard(client)


@atexit.register
def _close_live_clients() -> None:
    """A script that forgets close() still sends failsafe before the process ends."""
    for client in list(_live_clients):
        client.close()


def install_signal_handlers(
    client: BoardClient,
    signals: Iterable[signal.Signals] | None = None,
) -> None:
    """On SIGTERM / SIGHUP (an SSH drop): failsafe if armed, close, then exit.

    Call from the main thread (Python runs signal handlers there). A handler
    that was installed before is called after the client closed; otherwise the
    process exits with status 128 + signal number (SystemExit, so `finally`
    blocks and terminal restoration still run).
    """
    if signals is None:
        signals = [s for s in (signal.SIGTERM, getattr(signal, "SIGHUP", None)) if s is not None]
    ref = weakref.ref(client)
    for sig in signals:
        previous = signal.getsignal(sig)

        def handler(
            signum: int,
            frame: FrameType | None,
            previous: object = previous,
        ) -> None:
            c = ref()
            if c is not None:
                with contextlib.suppress(FapError):
                    c.close()
            if callable(previous):
                previous(signum, frame)
            elif previous != signal.SIG_IGN:
                raise SystemExit(128 + signum)

        signal.signal(sig, handler)
