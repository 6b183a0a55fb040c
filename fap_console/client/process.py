"""The process-level safety net: every live client is closed at exit (failsafe first if armed).

Signals are not handled here: fap_console/signals.py is the console's one mechanism,
and a signal that ends a script through it (`signals.raising()`: SystemExit) still
runs this at exit."""

from __future__ import annotations

import atexit
from typing import TYPE_CHECKING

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
