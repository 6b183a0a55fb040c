"""Helpers for your own pilot tests of the console (pytest + Textual's `run_test`).

The pytest plugin (`fap_console.pytest_plugin`, loaded by pytest when fap-console
is installed) hands a test these as fixtures: `fap_console`, a `PilotConsole` on a
fresh emulated board, and `fap_board`, that board. Without the plugin:

    from fap_console.testing import STEADY, settle, wait_until

    app = create_app(emulator="baud=0", record=False, **STEADY)
    async with app.run_test(size=(80, 24)) as pilot:
        await wait_until(app, lambda s: s.link == "CONNECTED")

`STEADY` turns off what makes a screen differ from run to run (animations, the
cursor's blink, the status line's and the read-backs' repaint throttles), so
every change shows at the next refresh. `wait_until` lets the app run until the
client's state holds a condition; `settle` until the screen shows the client's
latest state; `is_current` says whether it does now. A question (arm, unlock the
throttle, another port) is answered only by a key typed after it is asked, as a person
reads it first: `asked` waits for that moment (`press("a")`, `asked`, `press("y")`).

What a test may read of a `Snapshot` (fap_console.state), and rely on across
releases, is `SNAPSHOT_FIELDS` (the README lists them with their meaning).
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import AsyncIterator, Awaitable, Callable
from typing import TYPE_CHECKING, Any

from .state import Snapshot
from .tui.app import ConsoleApp
from .tui.screens.dialog import Dialog
from .tui.textual_compat import repaint_pending, screen_text, short_idle_waits

if TYPE_CHECKING:
    from textual.pilot import Pilot

    from emulator import Board

    from .config import ConsoleConfig

STEADY: dict[str, Any] = {
    "animations": False,
    "blink_cursors": False,
    "status_period": 0.0,
    "readback_hz": 0.0,
}
"""`create_app` settings for tests: no animation, no blink, no repaint throttle."""

SNAPSHOT_FIELDS = (
    "link",
    "link_detail",
    "control",
    "arm",
    "servos",
    "rtt",
    "counters",
    "polling",
    "poll_hz",
    "fast_write",
    "readback_stale",
    "control_timeline",
    "capture_path",
    "capture_failed",
    "port",
    "baud",
)
"""The `Snapshot` fields a pilot test may read (the others are the screen's bookkeeping)."""

POLL = 0.01
"""Seconds between looks at the state while waiting: the app runs in between."""


async def wait_until(
    app: ConsoleApp, predicate: Callable[[Snapshot], object], timeout: float = 5.0
) -> Snapshot:
    """Let `app` run until `predicate(app.client.snapshot())` holds; returns that snapshot.

    Raises TimeoutError naming the state reached if it does not within `timeout` s.
    The screen may not show it yet: `settle` waits for that.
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
        await asyncio.sleep(POLL)


async def asked(app: ConsoleApp, timeout: float = 5.0) -> None:
    """Let `app` run until the screen on top is a dialog that is asked, and so takes the
    next key as its answer (a key typed before an arm or unlock question answers nothing).

    Raises TimeoutError naming the screen on top if none is asked within `timeout` s.
    """
    deadline = time.monotonic() + timeout
    while not (isinstance(app.screen, Dialog) and app.screen.is_mounted):
        if time.monotonic() > deadline:
            raise TimeoutError(f"no question asked within {timeout:g} s ({app.screen!r} on top)")
        await asyncio.sleep(POLL)


def is_current(app: ConsoleApp) -> bool:
    """True when every pane shows the client's latest snapshot and events, painted."""
    return app.shows(app.client.snapshot()) and not repaint_pending(app.screen)


async def settle(app: ConsoleApp, timeout: float = 5.0) -> Snapshot:
    """Let `app` run until its screen shows the client's latest state; returns that state.

    While the client polls, its state moves ten times a second and the screen
    follows at its next refresh, so `is_current` right after `wait_until` may be
    False. This waits for a moment when every pane shows the newest snapshot and
    every event, with nothing left to paint, and returns the snapshot shown: what
    the screen says (an SVG from `app.export_screenshot()`, a widget's text) matches
    it. Raises TimeoutError if the screen does not catch up within `timeout` s.
    """
    deadline = time.monotonic() + timeout
    while True:
        snapshot = app.client.snapshot()
        if app.shows(snapshot) and not repaint_pending(app.screen):
            return snapshot
        if time.monotonic() > deadline:
            raise TimeoutError(f"the screen did not catch up with the client within {timeout:g} s")
        await asyncio.sleep(POLL)


class PilotConsole:
    """The console on an emulated board, for a pilot test (the `fap_console` fixture).

    `app` is the ConsoleApp, `board` the emulator's Board it talks to. Run the
    app with `run(scenario)` (a plain test function) or `async with run_test()`
    (an async test); either presses keys without textual's idle waits. An app
    runs once.
    """

    def __init__(self, app: ConsoleApp, board: Board) -> None:
        self.app = app
        self.board = board

    def snapshot(self) -> Snapshot:
        """The client's state now."""
        return self.app.client.snapshot()

    async def wait_until(
        self, predicate: Callable[[Snapshot], object], timeout: float = 5.0
    ) -> Snapshot:
        """`wait_until(app, ...)`: the app runs until the client's state holds `predicate`."""
        return await wait_until(self.app, predicate, timeout)

    async def settle(self, timeout: float = 5.0) -> Snapshot:
        """`settle(app)`: the app runs until the screen shows the client's latest state."""
        return await settle(self.app, timeout)

    async def asked(self, timeout: float = 5.0) -> None:
        """`asked(app)`: the app runs until a question is asked, ready for its answer."""
        await asked(self.app, timeout)

    def screen_text(self) -> str:
        """The screen as plain text, a line per row: what a person reads (`settle` first)."""
        return screen_text(self.app)

    @contextlib.asynccontextmanager
    async def run_test(self, size: tuple[int, int] = (80, 24)) -> AsyncIterator[Pilot[Any]]:
        """`app.run_test(size=...)` with fast key presses; yields Textual's Pilot."""
        with short_idle_waits():
            async with self.app.run_test(size=size) as pilot:
                yield pilot

    def run(
        self,
        scenario: Callable[[Pilot[Any]], Awaitable[None]],
        size: tuple[int, int] = (80, 24),
    ) -> None:
        """Run the app headless at `size` and await `scenario(pilot)` in it; the app is
        closed afterwards (failsafe first if the scenario left it armed)."""

        async def main() -> None:
            async with self.run_test(size) as pilot:
                await scenario(pilot)

        asyncio.run(main())


def open_console(
    board: Board,
    options: str = "baud=0",
    config: ConsoleConfig | None = None,
    record: str | None = None,
) -> PilotConsole:
    """A `PilotConsole` on `board` (opened as `fapemu://NAME?OPTIONS`: the options apply
    on the board's first open), steady for tests, capturing to `record` if given."""
    from .tui.factory import create_app

    url = board.url + (f"?{options}" if options else "")
    app = create_app(url, config, record=record if record is not None else False, **STEADY)
    return PilotConsole(app, board)
