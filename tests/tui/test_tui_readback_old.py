"""The read-back pane says whose values these are no more surely than the control badge
does, and which of them are old: one servo's read-back left behind while the others come
in has its row and its slider's mark say so, and the title says which, in words."""

from __future__ import annotations

from typing import Any

from textual.pilot import Pilot
from tui_support import armed, badge, board_of, drive, fast_app, until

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


def test_the_title_names_no_owner_while_the_badge_says_unknown() -> None:
    """DISARMED after a STOP, no probe asks who has control: once that is old news the
    badge says UNKNOWN, and the title said "the autopilot's commands" all the same."""
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        pane = app.query_one(ReadbackPane)
        await armed(pilot)
        await until(pilot, lambda: badge(app, "control") == "AUTOPILOT", "AUTOPILOT")
        assert "the autopilot's commands" in str(pane.border_title)
        await pilot.press("space")
        await until(pilot, lambda: badge(app, "control") == "UNKNOWN", "UNKNOWN", timeout=10)
        await until(pilot, lambda: str(pane.border_title) == "Board read-back", "no owner")

    drive(app, scenario)
