"""The port picker refuses what the command line refuses: a URL that can never open, and text
the mode bar could not show."""

from __future__ import annotations

from typing import Any

import pytest
from textual.pilot import Pilot
from tui_support import badge, drive, fast_app, open_dialog, shown, until

from fap_console.tui.screens.ports import PortPicker


@pytest.mark.parametrize(
    ("typed", "said"),
    [
        ("fapemu://?nosuch=1", "bad fapemu URL option: unknown option 'nosuch'"),
        ("fapemu://?mode=sideways", "mode: expected auto or manual"),
        ("socket://localhost", "expected socket://HOST:PORT"),
    ],
)
def test_a_url_that_can_never_open_is_refused_in_the_picker(typed: str, said: str) -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        port = app.session.port
        await open_dialog(pilot, PortPicker, "o")
        await pilot.press("tab", *typed, "enter")
        assert isinstance(app.screen, PortPicker)  # said, not tried
        assert said in shown(app.screen.query_one("#ports-error"))
        await pilot.press("escape")
        assert app.session.port == port  # still on the board it had

    drive(app, scenario)


def test_a_pasted_url_with_an_escape_is_refused_and_shown_escaped() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await open_dialog(pilot, PortPicker, "o")
        await pilot.press("tab")
        app.screen.query_one("#ports-url").value = "fapemu://\x1b[31m"
        await pilot.press("enter")
        assert isinstance(app.screen, PortPicker)
        error = shown(app.screen.query_one("#ports-error"))
        assert "\x1b" not in error
        assert error == "the URL holds U+001B (escape), character 10: type plain text"

    drive(app, scenario)
