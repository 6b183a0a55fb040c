"""A board that resets when the port opens: the mode bar says the console waits for it."""

from __future__ import annotations

from typing import Any

from textual.pilot import Pilot
from textual.widgets import Static
from tui_support import ManualClock, badge, drive, fast_app, shown, until

from emulator import get_board
from fap_console.client.boot import PROBE_TIMEOUT, RETRY, WAITING_BAR


def test_the_mode_bar_says_it_waits_for_a_board_that_resets_on_open(board_name: str) -> None:
    # The console's clock stands still unless the test moves it: WAITING holds as long as
    # the test looks (a real clock ended it 1.5 s in, seen or not on a loaded machine).
    clock = ManualClock()
    app = fast_app(f"fapemu://{board_name}?baud=0&boot=1500", clock=clock)

    async def scenario(pilot: Pilot[Any]) -> None:
        board = get_board(board_name)
        await until(pilot, lambda: app.client.snapshot().counters.tx_frames >= 1, "a boot read")
        clock.advance(PROBE_TIMEOUT)  # the board, rebooting, did not answer it
        await until(pilot, lambda: badge(app, "link") == "WAITING", "WAITING")
        detail = app.query_one("#mode-detail", Static)
        await until(pilot, lambda: shown(detail).strip() == WAITING_BAR, "the words")
        assert len(WAITING_BAR) <= 78  # one line on the mode bar at 80 columns
        await until(pilot, lambda: not board.booting, "the board's boot (1.5 s) over")
        sent = app.client.snapshot().counters.tx_frames

        def next_read_out() -> bool:
            if app.client.snapshot().counters.tx_frames > sent:
                return True
            clock.advance(RETRY / 10)  # up to the next boot read, and no further
            return False

        await until(pilot, next_read_out, "the next boot read")
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        assert WAITING_BAR not in shown(detail)

    drive(app, scenario)
