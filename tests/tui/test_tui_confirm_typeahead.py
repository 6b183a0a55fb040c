"""A yes typed before its question: `ay` in one burst (a quick typist over SSH, keys held
by a loaded machine) armed, with nobody having read what arming does. Only a key typed
after the question is asked answers it; one typed ahead answers nothing, and the dialog
says so. (The value entry is the opposite case: keys typed ahead are its value.)"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import pytest
from pty_console import Terminal, start_console, stop, wait
from pty_screen import Screen
from textual import events
from textual.pilot import Pilot
from textual.widgets import Static
from tui_support import badge, drive, fast_app, sent_writes, until

from fap_console.state import ArmState
from fap_console.tui.screens.confirm import TYPED_AHEAD, ArmConfirm


@pytest.mark.parametrize("answer", ["y", "Y", "escape", "n"])
def test_a_key_typed_before_the_arm_question_answers_nothing(answer: str) -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        # Both made before the app's loop has had a turn: as one read of a burst.
        app.post_message(events.Key("a", "a"))
        app.post_message(events.Key(answer, answer if len(answer) == 1 else None))
        await until(
            pilot,
            lambda: isinstance(app.screen, ArmConfirm) and app.screen.query("#typed-ahead"),
            "the question, saying the key typed ahead answered nothing",
        )
        notice = app.screen.query_one("#typed-ahead", Static)
        assert str(notice.render()) == TYPED_AHEAD
        assert app.client.snapshot().arm is ArmState.DISARMED
        assert sent_writes(app) == []
        # Typed now, after the question: answered as always.
        await pilot.press("y")
        await until(pilot, lambda: badge(app, "arm") == "ARMED", "ARMED by the y typed after")

    drive(app, scenario)


CONSOLE = """
from fap_console.tui.app import create_app
app = create_app(None, record=False, spark_hz=0)
app.run()
"""


@pytest.mark.pty
def test_ay_in_one_packet_asks_and_does_not_arm(tmp_path: Path) -> None:
    term = Terminal(24, 80)
    term.start()
    proc = start_console(term, ["-c", CONSOLE], tmp_path)
    text = Screen(term).text

    try:
        wait(lambda: "CONNECTED" in text(), "CONNECTED")
        os.write(term.master, b"ay")
        try:
            wait(lambda: "answered nothing" in text(), "the question, the y typed ahead unused")
        except AssertionError as error:
            raise AssertionError(f"{error}; the screen:\n{text()}") from None
        assert "Press y to arm" in text()
        assert "Servos: DISARMED" in text() or "DISARMED" in text()
        os.write(term.master, b"y")
        wait(lambda: "Servos: ARMED" in text(), "ARMED by the y typed after the question")
    finally:
        stop(proc, term)
