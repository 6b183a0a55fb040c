"""Helpers for the console's tests: drive an app, wait on state, read what the screen shows."""

from __future__ import annotations

import asyncio
import re
import threading
from collections.abc import Awaitable, Callable
from typing import Any

from rich.text import Text
from textual.pilot import Pilot
from textual.screen import Screen
from textual.widgets import RichLog, Static
from waiting import DEADLINE, wait_for_async

from emulator import Board
from fap_console.events import Traffic
from fap_console.protocol import FastWrite, SetServo
from fap_console.state import ErrorKind
from fap_console.testing import STEADY
from fap_console.tui.app import ConsoleApp, create_app
from fap_console.tui.screens.confirm import ArmConfirm
from fap_console.tui.widgets.errorlog import SHORT_NAMES, ErrorLog

FAST = "baud=0"
"""The built-in emulator without wire pacing: replies are instant."""


def board_of(app: ConsoleApp) -> Board:
    """The in-process board behind an app on the built-in emulator (or a fapemu:// port)."""
    board = app.session.board()
    assert board is not None
    return board


def fast_app(port: str | None = None, **kwargs: Any) -> ConsoleApp:
    """The console on an unpaced built-in emulator, no capture file, nothing blinking."""
    kwargs.setdefault("record", False)
    for name, value in STEADY.items():
        kwargs.setdefault(name, value)
    if port is None:
        kwargs.setdefault("emulator", FAST)
    return create_app(port, **kwargs)


def drive(
    app: ConsoleApp,
    scenario: Callable[[Pilot[Any]], Awaitable[None]],
    size: tuple[int, int] = (80, 24),
) -> None:
    """Run `scenario` against the app headless, then make sure the app is gone."""

    async def main() -> None:
        async with app.run_test(size=size) as pilot:
            await scenario(pilot)

    asyncio.run(main())


async def until(
    pilot: Pilot[Any], condition: Callable[[], object], what: str, timeout: float = DEADLINE
) -> None:
    """Let the app run until `condition()` holds; fail naming `what` after `timeout` s."""
    await wait_for_async(condition, what, lambda: pilot.pause(0.01), timeout)


async def open_dialog(pilot: Pilot[Any], kind: type[Screen[Any]], *keys: str) -> None:
    """Press `keys`, then wait until a `kind` screen is up with its focus set.

    Keys typed in the same breath would race the new screen: until it has focus,
    textual hands them to the screen below (as with a very fast typist).
    """
    app = pilot.app
    await pilot.press(*keys)

    def ready() -> bool:
        screen = app.screen
        # Mounted: a question takes as its answer only a key typed after it is asked.
        return (
            isinstance(screen, kind)
            and screen.is_mounted
            and (screen.focused is not None or not screen.focus_chain)
        )

    await until(pilot, ready, f"{kind.__name__} open, with focus")


def title_count(log: ErrorLog, kind: ErrorKind) -> int | None:
    """The count the log's title shows for `kind` (by its full or short name), if any."""
    text = log.title_line.text
    for name in (kind.value, SHORT_NAMES.get(kind, kind.value)):
        match = re.search(rf"(?:^Log: |· ){re.escape(name)} (\d+)", text)
        if match:
            return int(match.group(1))
    return None


def shown(widget: Static) -> str:
    """The text a Static shows."""
    content = widget.content
    return content.plain if isinstance(content, Text) else str(content)


def log_text(log: RichLog) -> str:
    """Every line a log pane holds, as plain text: one per entry in the error log,
    however the pane wraps them."""
    if isinstance(log, ErrorLog):
        return "\n".join(log.entry_texts)
    return "\n".join(strip.text for strip in log.lines)


def badge(app: ConsoleApp, name: str) -> str:
    """The word on a mode badge: `link`, `control` or `arm`."""
    return shown(app.query_one(f"#{name}-badge", Static)).strip()


def sent_writes(app: ConsoleApp, cursor: int = 0) -> list[SetServo | FastWrite]:
    """Servo frames the client put on the wire after `cursor` (its own Traffic events)."""
    _, events = app.client.events_since(cursor)
    return [
        e.frame
        for e in events
        if isinstance(e, Traffic) and e.dir == "tx" and isinstance(e.frame, SetServo | FastWrite)
    ]


def cursor_now(app: ConsoleApp) -> int:
    return app.client.events_since(0)[0]


async def say_yes(
    pilot: Pilot[Any], kind: type[Screen[Any]], opener: str, answer: str = "y"
) -> None:
    """Open a question with `opener` and, once it is asked, answer `answer`: a key typed
    before the question is asked answers nothing (as a person reads it first)."""
    await open_dialog(pilot, kind, opener)
    await pilot.press(answer)


async def armed(pilot: Pilot[Any]) -> None:
    """Arm through the confirmation and wait until the failsafe values are echoed."""
    app = pilot.app
    assert isinstance(app, ConsoleApp)
    await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
    await say_yes(pilot, ArmConfirm, "a")
    failsafe = app.config.failsafe
    await until(
        pilot,
        lambda: tuple(s.acknowledged for s in app.client.snapshot().servos) == failsafe,
        "failsafe values echoed after arming",
    )
    await until(pilot, lambda: badge(app, "arm") == "ARMED", "ARMED badge")


class ManualClock:
    """A monotonic clock that moves only when told: round trips read 0 ms, rates stand still."""

    def __init__(self, start: float = 1000.0) -> None:
        self._t = start
        self._lock = threading.Lock()

    def __call__(self) -> float:
        with self._lock:
            return self._t

    def advance(self, seconds: float) -> None:
        with self._lock:
            self._t += seconds


class WallClock:
    """Unix time that follows a ManualClock from a fixed moment (2025-01-02 03:04:05 UTC)."""

    EPOCH = 1735787045.0

    def __init__(self, clock: ManualClock) -> None:
        self._clock = clock
        self._start = clock()

    def __call__(self) -> float:
        return self.EPOCH + (self._clock() - self._start)
