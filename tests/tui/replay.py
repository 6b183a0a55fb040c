"""Terminal replay: the bytes the console really writes, fed to a VT emulator (pyte).

`ReplayDriver` is a textual driver (passed as `App(driver_class=...)`, run with
`run_test(headless=False)`: both public API) whose `write` feeds a pyte screen of
the app's size instead of a terminal. `check_terminal` then compares that screen,
cell by cell (character, colours, attributes), with a forced full repaint of the
same moment: every widget refreshed, and the bytes of that repaint fed to a fresh
pyte screen. Any cell the incremental repaints got wrong shows as a difference.
"""

from __future__ import annotations

import dataclasses
import weakref
from typing import Any

import pyte
from textual.app import App
from textual.drivers.headless_driver import HeadlessDriver
from textual.pilot import Pilot
from tui_support import DEADLINE, until

from fap_console.client import BoardClient
from fap_console.events import ClientEvent
from fap_console.state import Snapshot
from fap_console.tui.textual_compat import one_shot_timer_pending, repaint_pending

_TERMINALS: weakref.WeakKeyDictionary[App[Any], Terminal] = weakref.WeakKeyDictionary()


class Terminal:
    """A pyte screen and everything written to it."""

    def __init__(self, width: int, height: int) -> None:
        self.screen = pyte.Screen(width, height)
        self._stream = pyte.Stream(self.screen)
        self.written: list[str] = []

    def feed(self, data: str) -> None:
        self.written.append(data)
        self._stream.feed(data)

    def resize(self, width: int, height: int) -> None:
        self.screen.resize(height, width)

    @property
    def size(self) -> tuple[int, int]:
        return self.screen.columns, self.screen.lines


class ReplayDriver(HeadlessDriver):
    """The headless driver, but not headless: textual renders to it, and it feeds pyte."""

    def __init__(self, app: App[Any], **kwargs: Any) -> None:
        super().__init__(app, **kwargs)
        width, height = kwargs.get("size") or (80, 24)
        _TERMINALS[app] = Terminal(width, height)

    @property
    def is_headless(self) -> bool:
        return False

    def write(self, data: str) -> None:
        _TERMINALS[self._app].feed(data)


def terminal(app: App[Any]) -> Terminal:
    return _TERMINALS[app]


Grid = list[list[pyte.screens.Char]]


def grid(screen: pyte.Screen) -> Grid:
    return [[screen.buffer[y][x] for x in range(screen.columns)] for y in range(screen.lines)]


def _row_text(row: list[pyte.screens.Char]) -> str:
    return "".join(c.data for c in row)


def differences(live: Grid, truth: Grid) -> list[str]:
    """One line per row that differs: both texts, and the first differing cell."""
    out = []
    for y, (a, b) in enumerate(zip(live, truth, strict=True)):
        if a != b:
            x = next(i for i, (p, q) in enumerate(zip(a, b, strict=True)) if p != q)
            out.append(
                f"row {y:2} col {x:3}: terminal {_row_text(a)!r}\n"
                f"             full render {_row_text(b)!r}\n"
                f"             cell {a[x]} vs {b[x]}"
            )
    return out


async def settle(pilot: Pilot[Any]) -> None:
    """Wait until every repaint asked for has been written to the terminal: nothing
    pending on the screen after the app's messages are all handled, twice in a row
    with nothing written in between (a mount or a recompose posts more messages)."""
    app = pilot.app
    term = terminal(app)

    def quiet() -> bool:
        pending = repaint_pending(app.screen)
        timer = one_shot_timer_pending(app.screen)
        assert pending is not None and timer is not None, "textual changed: see textual_compat"
        return not pending and not timer

    seen = -1
    while seen != len(term.written):
        seen = len(term.written)
        await pilot.pause()
        await until(pilot, quiet, "the screen's repaints written", timeout=DEADLINE)


async def full_repaint(pilot: Pilot[Any]) -> Grid:
    """What a full repaint of the screen as it is now puts on a blank terminal."""
    app = pilot.app
    term = terminal(app)
    mark = len(term.written)
    for widget in app.screen.walk_children(with_self=True):
        widget.refresh()
    app.screen.refresh()
    await until(pilot, lambda: len(term.written) > mark, "the full repaint written")
    await settle(pilot)
    fresh = Terminal(*term.size)
    for data in term.written[mark:]:
        fresh.feed(data)
    return grid(fresh.screen)


async def check_terminal(pilot: Pilot[Any], what: str) -> None:
    """Fail if what the terminal shows differs, in any cell, from a full render."""
    await settle(pilot)
    live = grid(terminal(pilot.app).screen)
    truth = await full_repaint(pilot)
    diff = differences(live, truth)
    assert not diff, f"after {what}, the terminal shows what the console never drew:\n" + (
        "\n".join(diff)
    )


class ScriptedClient(BoardClient):
    """A client whose state the test writes: `snapshot()` is `script`, `events_since`
    reads `scripted_events`. It never opens its port (`start` does nothing), so nothing
    changes the screen but the test. Intents (arm, set_servo, ...) go to the real
    client core as usual; only what it shows is scripted."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.script: Snapshot = super().snapshot()
        self.scripted_events: list[ClientEvent] = []

    def start(self) -> None:
        pass

    def update(self, **changes: Any) -> None:
        self.script = dataclasses.replace(self.script, seq=self.script.seq + 1, **changes)

    def snapshot(self) -> Snapshot:
        return self.script

    def events_since(self, cursor: int) -> tuple[int, list[ClientEvent]]:
        return len(self.scripted_events), self.scripted_events[cursor:]
