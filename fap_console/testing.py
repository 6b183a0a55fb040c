"""Helpers for your own pilot tests of the console (pytest + Textual's `run_test`).

    from fap_console.testing import STEADY, wait_until

    app = create_app(emulator="baud=0", record=False, **STEADY)
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_until(app, lambda s: s.link == "CONNECTED")

`STEADY` turns off what makes a screen differ from run to run (animations, the
cursor's blink, the status line's and the read-backs' repaint throttles), so
every change shows at the next refresh. `wait_until` lets the app run until the
client's state holds a condition; `is_current` says whether the screen shows it.
"""

from __future__ import annotations

import asyncio
import time
from collections.abc import Callable
from typing import Any

from .state import Snapshot
from .tui.app import ConsoleApp
from .tui.widgets.status import status_fields

STEADY: dict[str, Any] = {
    "animations": False,
    "blink_cursors": False,
    "status_period": 0.0,
    "readback_hz": 0.0,
}
"""`create_app` settings for tests: no animation, no blink, no repaint throttle."""


async def wait_until(
    app: ConsoleApp, predicate: Callable[[Snapshot], object], timeout: float = 5.0
) -> Snapshot:
    """Let `app` run until `predicate(app.client.snapshot())` holds.

    Raises TimeoutError naming the state reached if it does not within `timeout` s.
    """
    deadline = time.monotonic() + timeout
    while True:
        snapshot = app.client.snapshot()
        if predicate(snapshot):
            return snapshot
        if time.monotonic() > deadline:
            raise TimeoutError(
                f"state not reached within {timeout:g} s "
                f"(link {snapshot.link}, {snapshot.control}, {snapshot.arm})"
            )
        await asyncio.sleep(0.01)


def is_current(app: ConsoleApp) -> bool:
    """True when every pane shows the client's latest snapshot and events."""
    snapshot = app.client.snapshot()
    # The app's own record of what it last showed (no test flag in the product).
    return (
        app._seq == snapshot.seq
        and app._shown_readbacks == tuple(s.readback for s in snapshot.servos)
        and app._cursor == app.client.events_since(app._cursor)[0]
        and app._statusline.fields == status_fields(snapshot)
    )
