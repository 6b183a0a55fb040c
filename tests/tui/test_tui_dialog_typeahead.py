"""Keys that reach the value entry before its field has focus, as a loaded machine or a
slow SSH link delivers them: the dialog on the stack (perhaps drawn), its field not yet
focused, the keys already on their way. They were lost (seen: the exact-value entry left
open and empty at load 11), or, split by the focus arriving mid-burst, taken out of order."""

from __future__ import annotations

import asyncio
import os
from pathlib import Path
from typing import Any

import pytest
from pty_console import Terminal, arm, start_console, stop, wait
from pty_screen import Screen
from textual import events
from textual.app import App
from textual.pilot import Pilot
from tui_support import (
    armed,
    badge,
    cursor_now,
    drive,
    fast_app,
    log_text,
    open_dialog,
    sent_writes,
    until,
)

from fap_console.protocol import ServoRange, SetServo
from fap_console.tui.app import ConsoleApp
from fap_console.tui.screens.dialog import held_for_a_dialog
from fap_console.tui.screens.value_entry import ValueEntry
from fap_console.tui.widgets.errorlog import ErrorLog
from fap_console.tui.widgets.servos import ServoPane

RANGE = ServoRange(20.0, 80.0)


class Host(App[None]):
    """A bare app that asks the dialogs first, as the console's own `on_event` does."""

    async def on_event(self, event: events.Event) -> None:
        if not held_for_a_dialog(self, event):
            await super().on_event(event)


def keys_of(text: str) -> list[tuple[str, str | None]]:
    """`text` as keys; `<` is backspace, `\\r` Enter."""
    named = {"<": ("backspace", None), "\r": ("enter", None)}
    return [named.get(c, (c, c)) for c in text]


async def typed_before_focus(app: App[Any], text: str) -> list[int | None]:
    """Open the value entry and post `text`'s keys in the same turn of the app's loop,
    before the entry's screen has had a turn to mount; what the entry dismissed with."""
    results: list[int | None] = []
    async with app.run_test() as pilot:
        app.push_screen(ValueEntry(1, "rudder", RANGE, 128), results.append)
        for key, character in keys_of(text):
            app.post_message(events.Key(key, character))
        await until(pilot, lambda: results, "the entry's result")
    return results


@pytest.mark.parametrize(
    ("typed", "value"), [("99\r", 99), ("0x3a\r", 0x3A), ("45°\r", RANGE.value(45))]
)
def test_a_value_typed_before_the_field_has_focus_is_the_value_entered(
    typed: str, value: int
) -> None:
    assert asyncio.run(typed_before_focus(Host(), typed)) == [value]


def test_the_console_hands_keys_typed_ahead_to_the_entry() -> None:
    assert asyncio.run(typed_before_focus(fast_app(), "99\r")) == [99]


def test_keys_held_before_the_entry_mounts_are_applied_in_order() -> None:
    """All of a burst held (the entry not yet mounted): a correction in it counts, and what
    is not text (escape, STOP's space) is not held but goes on as usual."""
    entry = ValueEntry(1, "rudder", RANGE, 128)
    assert not entry.type_ahead(events.Key("space", " "))
    assert not entry.type_ahead(events.Key("escape", None))
    assert all(entry.type_ahead(events.Key(k, c)) for k, c in keys_of("45<0\r"))
    after = [events.Key("7", "7"), events.Key("escape", None)]
    assert all(entry.type_ahead(key) for key in after), "typed after the Enter: held too"
    results: list[int | None] = []

    async def main() -> None:
        app = Host()
        async with app.run_test() as pilot:
            app.push_screen(entry, results.append)
            await until(pilot, lambda: results, "the entry's result")

    asyncio.run(main())
    assert results == [40]
    assert entry.keys_after() == after, "for the screen below, in order"


CONSOLE = """
from fap_console.tui.app import create_app
app = create_app(None, record=False, spark_hz=0)
app.run()
"""


@pytest.mark.pty
def test_select_and_value_in_one_packet_reach_that_servo(tmp_path: Path) -> None:
    """`2=99` and Enter in one write, as an SSH link sends a quick typist's keys: servo 2
    gets 99 (the selection, the entry and the value each in the order typed)."""
    term = Terminal(24, 80)
    term.start()
    proc = start_console(term, ["-c", CONSOLE], tmp_path)
    rows = Screen(term).display

    def row_of(name: str) -> str:
        return next((row for row in rows() if name in row[:12]), "")

    try:
        arm(term)
        wait(lambda: "Servos: ARMED" in "\n".join(rows()), "ARMED")
        os.write(term.master, b"2=99\r")
        try:
            wait(lambda: " 99  " in row_of("elevator"), "servo 2 at 99")
            wait(lambda: "exact value" not in "\n".join(rows()), "the entry closed")
        except AssertionError as error:
            raise AssertionError(f"{error}; the screen:\n" + "\n".join(rows())) from None
        assert " 128  " in row_of("rudder"), "servo 1 untouched"
    finally:
        stop(proc, term)


def test_a_key_typed_before_the_one_that_opens_the_entry_is_the_main_screen_s() -> None:
    """`m1=77` and Enter in one burst: `1` and `=` are priority bindings and run as they
    come, while `m` goes on through the screen's own queue, so it reached the value entry
    `=` had opened (seen in a loaded run: the switch never flipped, the key went into the
    value's field). Typed before `=`, it flips the switch; the entry takes only 77."""
    app = fast_app()

    async def scenario() -> None:
        async with app.run_test() as pilot:
            await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
            for key, character in [("m", "m"), ("1", "1"), ("equals_sign", "="), *keys_of("77\r")]:
                app.post_message(events.Key(key, character))
            log = app.query_one(ErrorLog)
            await until(pilot, lambda: "servo 1 = 77" in log_text(log), "the value entered")
            await until(pilot, lambda: "switch set to manual" in log_text(log), "the switch")
            assert not isinstance(app.screen, ValueEntry)
            board = app.session.board()
            assert board is not None and str(board.mode) == "manual"

    asyncio.run(scenario())


def servo_writes(app: ConsoleApp, cursor: int = 0) -> list[tuple[int, int]]:
    """(servo, value) of every servo frame sent after `cursor`."""
    return [(f.servo, f.value) for f in sent_writes(app, cursor) if isinstance(f, SetServo)]


def acknowledged(app: ConsoleApp) -> tuple[int | None, ...]:
    return tuple(s.acknowledged for s in app.client.snapshot().servos)


async def burst(pilot: Pilot[Any], text: str) -> None:
    """`text`'s keys posted in one turn of the app's loop, as one packet of an SSH link
    brings them."""
    names = {"=": "equals_sign", " ": "space"}
    for key, character in keys_of(text):
        pilot.app.post_message(events.Key(names.get(key, key), character))


@pytest.mark.parametrize("opened", [False, True], ids=["entry-not-mounted", "entry-focused"])
def test_keys_typed_after_the_entry_s_enter_reach_the_screen_below_in_order(
    opened: bool,
) -> None:
    """`1=99`, Enter, `2=77`, Enter in one burst: both servos set. The keys after the first
    Enter went to the entry about to close, and were lost (servo 2 untouched, or a second
    entry left open with half a value). With the entry open first, only `99`, Enter and
    what follows come in the burst."""
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        if opened:
            await open_dialog(pilot, ValueEntry, "1", "equals_sign")
            await burst(pilot, "99\r2=77\r")
        else:
            await burst(pilot, "1=99\r2=77\r")
        await until(pilot, lambda: acknowledged(app)[:2] == (99, 77), "servos 1 and 2 set")
        await until(pilot, lambda: not isinstance(app.screen, ValueEntry), "the entries closed")
        assert [w for w in servo_writes(app) if w[0] in (1, 2)][-2:] == [(1, 99), (2, 77)]

    drive(app, scenario)


def test_keys_typed_after_a_refused_value_go_on_into_the_entry() -> None:
    """`999` is refused (over 255); the keys typed after its Enter in the same burst edit
    the field as typed (two backspaces, a 9: 99) and the next Enter sets it; then `2`
    selects servo 2 on the main screen."""
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        await burst(pilot, "1=999\r<<9\r2")
        await until(pilot, lambda: acknowledged(app)[0] == 99, "servo 1 at 99")
        await until(pilot, lambda: not isinstance(app.screen, ValueEntry), "the entry closed")
        pane = app.query_one(ServoPane)
        await until(pilot, lambda: pane.selected.number == 2, "servo 2 selected")
        assert 999 not in [value for _, value in servo_writes(app)]

    drive(app, scenario)


def test_stop_in_a_burst_drops_the_keys_typed_before_it() -> None:
    """`1=99`, Enter, `a`, space, `4` in one burst: STOP goes ahead of the keys the entry
    held, and none of them acts after it (a value typed before STOP is not sent after it,
    an arm typed before it asks nothing); `4`, typed after STOP, selects servo 4."""
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        mark = cursor_now(app)
        await burst(pilot, "1=99\ra 4")
        pane = app.query_one(ServoPane)
        await until(pilot, lambda: pane.selected.number == 4, "servo 4 selected")
        assert len(app.screen_stack) == 1, f"a dialog open: {app.screen}"
        assert badge(app, "arm") == "DISARMED"
        assert (1, 99) not in servo_writes(app, mark)

    drive(app, scenario)


def test_an_enter_no_field_takes_holds_no_key() -> None:
    """Focus off the field (a click elsewhere): its Enter submits nothing, so nothing is
    waiting for an answer, and escape after it still cancels the entry."""
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        await open_dialog(pilot, ValueEntry, "1", "equals_sign")
        app.screen.set_focus(None)
        await pilot.press("enter", "escape")
        await until(pilot, lambda: len(app.screen_stack) == 1, "the entry cancelled")

    drive(app, scenario)
