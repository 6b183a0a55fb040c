"""A board that resets when the port opens: the mode bar says the console waits for it."""

from __future__ import annotations

from typing import Any

from textual.pilot import Pilot
from textual.widgets import Static
from tui_support import badge, drive, fast_app, shown, until

from fap_console.bootwait import WAITING_BAR


def test_the_mode_bar_says_it_waits_for_a_board_that_resets_on_open() -> None:
    app = fast_app("fapemu://?baud=0&boot=1500")

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "WAITING", "WAITING")
        detail = app.query_one("#mode-detail", Static)
        await until(pilot, lambda: shown(detail).strip() == WAITING_BAR, "the words")
        assert len(WAITING_BAR) <= 78  # one line on the mode bar at 80 columns
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED", 5)
        assert WAITING_BAR not in shown(detail)

    drive(app, scenario)
