"""One servo's read-back left behind while the others come in: its row and its slider's
mark say it is old, the pane's title says which, in words (NO_COLOR)."""

from __future__ import annotations

from typing import Any

from textual.pilot import Pilot
from tui_support import badge, board_of, drive, fast_app, until

from fap_console.state import ServoView
from fap_console.tui.app import ConsoleApp
from fap_console.tui.widgets.readback import ReadbackPane
from fap_console.tui.widgets.slider import STALE_READBACK_GLYPH, ServoSlider

OLD = "OLD, not read while the others are"


def servos(app: ConsoleApp) -> tuple[ServoView, ...]:
    return app.client.snapshot().servos


def test_a_servo_whose_reads_all_fail_is_shown_old_until_read_again() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        pane = app.query_one(ReadbackPane)
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        await until(pilot, lambda: all(s.readback is not None for s in servos(app)), "read-backs")
        assert OLD not in str(pane.border_title)
        board_of(app).set_fault("drop", 2)  # a poll's 0x06 or its 0x04 loses every answer
        await until(pilot, lambda: OLD in str(pane.border_title), "the old servos named")
        old = {n for n, s in enumerate(servos(app), start=1) if s.readback_old}
        assert old in ({4}, {1, 2, 3})
        assert f"servo {', '.join(map(str, sorted(old)))} {OLD}" in str(pane.border_title)
        sliders = {s.number: s for s in app.query(ServoSlider)}
        await until(pilot, lambda: all(sliders[n].readback_stale for n in old), "old marks")
        assert not any(sliders[n].readback_stale for n in set(sliders) - old)
        assert STALE_READBACK_GLYPH in sliders[min(old)].render_line(0).text
        board_of(app).clear_faults()
        await until(pilot, lambda: OLD not in str(pane.border_title), "fresh again")
        assert not any(s.readback_stale for s in sliders.values())

    drive(app, scenario)
