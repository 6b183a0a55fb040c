"""Once armed, the throttle (failsafe 0) stays LOCKED until its own yes: `u`, then `y`; once per
arming. STOP and disarming lock it again. A locked throttle's moves never reach the client."""

from __future__ import annotations

from typing import Any

import pytest
from textual.pilot import Pilot
from tui_support import armed, board_of, cursor_now, drive, fast_app, log_text, open_dialog, until

from fap_console.events import Traffic
from fap_console.protocol import SetServo
from fap_console.state import ArmState
from fap_console.tui.screens.confirm import UnlockConfirm
from fap_console.tui.screens.value_entry import ValueEntry
from fap_console.tui.widgets.errorlog import ErrorLog
from fap_console.tui.widgets.slider import ServoSlider


def throttle_frames(app: Any, since: int) -> list[SetServo]:
    """Every servo 3 command the client put on the wire after `since`."""
    _, events = app.client.events_since(since)
    return [
        e.frame
        for e in events
        if isinstance(e, Traffic)
        and e.dir == "tx"
        and isinstance(e.frame, SetServo)
        and e.frame.servo == 3
    ]


def test_armed_the_throttle_is_locked_and_says_how_to_unlock_it_on_its_track() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        throttle = app.query_one("#servo-3", ServoSlider)
        rudder = app.query_one("#servo-1", ServoSlider)
        assert throttle.locked and not rudder.locked
        assert "LOCKED: u unlocks the throttle" in throttle.render().plain
        assert "throttle LOCKED" in str(app.query_one("#servos").border_title)
        start = cursor_now(app)
        await pilot.press("3", "end", "pageup", "c", "right")
        log = app.query_one(ErrorLog)
        await until(pilot, lambda: "is LOCKED: u unlocks the throttle" in log_text(log), "note")
        await open_dialog(pilot, ValueEntry, "equals_sign")
        await pilot.press(*"200", "enter")
        await until(pilot, lambda: not isinstance(app.screen, ValueEntry), "entry closed")
        await pilot.press("1", "end")  # the rudder moves as ever
        await until(pilot, lambda: board_of(app).commanded[0] == 255, "the rudder at 255")
        assert throttle_frames(app, start) == []
        assert board_of(app).commanded[2] == 0
        assert app.client.snapshot().arm is ArmState.ARMED

    drive(app, scenario)


@pytest.mark.parametrize("relock", ["space", "a"], ids=["STOP", "disarm"])
def test_u_and_y_unlock_it_for_this_arming_only(relock: str) -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        await open_dialog(pilot, UnlockConfirm, "u")
        await pilot.press("n")  # any other key keeps it locked
        await until(pilot, lambda: not isinstance(app.screen, UnlockConfirm), "answered")
        start = cursor_now(app)
        await pilot.press("3", "end")
        await until(pilot, lambda: "still LOCKED" in log_text(app.query_one(ErrorLog)), "no")
        assert throttle_frames(app, start) == []
        await open_dialog(pilot, UnlockConfirm, "u")
        await pilot.press("y")
        throttle = app.query_one("#servo-3", ServoSlider)
        await until(pilot, lambda: not throttle.locked, "the throttle unlocked")
        await pilot.press("3", "end")
        await until(pilot, lambda: board_of(app).commanded[2] == 255, "the throttle at 255")
        await pilot.press(relock)
        await until(pilot, lambda: app.client.snapshot().arm is ArmState.DISARMED, "DISARMED")
        await armed(pilot)
        assert throttle.locked and "u unlocks the throttle" in throttle.render().plain
        start = cursor_now(app)
        await pilot.press("3", "end")
        await until(pilot, lambda: "is LOCKED" in log_text(app.query_one(ErrorLog)), "note")
        assert throttle_frames(app, start) == []
        assert board_of(app).commanded[2] == 0

    drive(app, scenario)


def test_stop_while_the_unlock_question_is_up_leaves_it_locked() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        await open_dialog(pilot, UnlockConfirm, "u")
        await pilot.press("space")  # STOP, on every screen: the question closes unanswered
        await until(pilot, lambda: app.client.snapshot().arm is ArmState.DISARMED, "DISARMED")
        assert not isinstance(app.screen, UnlockConfirm)
        await armed(pilot)
        assert app.query_one("#servo-3", ServoSlider).locked
        assert app.throttle.holds(3)

    drive(app, scenario)


def test_u_is_offered_only_armed_with_a_lock_to_open() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: app.client.snapshot().link.value == "CONNECTED", "CONNECTED")
        assert "u" not in footer_keys(app)
        await pilot.press("u")
        assert not isinstance(app.screen, UnlockConfirm)  # disarmed: nothing to unlock
        await armed(pilot)
        await until(pilot, lambda: "u" in footer_keys(app), "u in the footer")
        await open_dialog(pilot, UnlockConfirm, "u")
        await pilot.press("y")
        await until(pilot, lambda: "u" not in footer_keys(app), "u gone once unlocked")

    drive(app, scenario)


def footer_keys(app: Any) -> list[str]:
    from textual.widgets._footer import FooterKey

    return [key.key for key in app.screen.query(FooterKey)]
