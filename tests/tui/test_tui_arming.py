"""Arming from the console: the y confirmation, locked sliders, STOP from dialogs, quit."""

from __future__ import annotations

from typing import Any

from textual import events
from textual.command import CommandPalette
from textual.pilot import Pilot
from textual.screen import Screen
from textual.widgets import Footer
from textual.widgets._footer import FooterKey
from tui_support import (
    armed,
    badge,
    board_of,
    cursor_now,
    drive,
    fast_app,
    log_text,
    open_dialog,
    say_yes,
    sent_writes,
    title_count,
    until,
)

from fap_console.protocol import SetServo
from fap_console.state import ArmState, ErrorKind
from fap_console.tui.screens.confirm import ArmConfirm, SwitchConfirm, UnlockConfirm
from fap_console.tui.screens.help import HelpScreen
from fap_console.tui.screens.value_entry import ValueEntry
from fap_console.tui.widgets.errorlog import ErrorLog
from fap_console.tui.widgets.servos import ServoPane
from fap_console.tui.widgets.slider import ServoSlider


def test_starts_disarmed_and_only_y_arms() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        assert badge(app, "arm") == "DISARMED"
        board = board_of(app)
        for cancel in ("n", "escape", "q", "enter"):
            await open_dialog(pilot, ArmConfirm, "a")
            await pilot.press(cancel)
            assert not isinstance(app.screen, ArmConfirm), cancel
            assert app.client.snapshot().arm is ArmState.DISARMED, cancel
        assert "arming cancelled" in log_text(app.query_one(ErrorLog))
        assert sent_writes(app) == []
        await armed(pilot)
        assert tuple(board.commanded) == app.config.failsafe
        # `a` again disarms at once: no question when making things safer.
        await pilot.press("a")
        await until(pilot, lambda: badge(app, "arm") == "DISARMED", "DISARMED after a")
        await say_yes(pilot, ArmConfirm, "a", "Y")  # caps lock on: still yes
        await until(pilot, lambda: badge(app, "arm") == "ARMED", "ARMED after Y")

    drive(app, scenario)


def test_locked_sliders_send_nothing_and_say_so() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        slider = app.query_one("#servo-1", ServoSlider)
        assert "LOCKED" in slider.render().plain
        assert "LOCKED" in str(app.query_one("#servos").border_title)
        start = cursor_now(app)
        await pilot.press("right", "pageup", "end", "c", "2", "left")
        log = app.query_one(ErrorLog)
        await until(pilot, lambda: "console is DISARMED" in log_text(log), "refusal in the log")
        await until(pilot, lambda: title_count(log, ErrorKind.REFUSED), "refusal count")
        assert sent_writes(app, start) == []
        assert slider.value is None

    drive(app, scenario)


def test_slider_keys_send_the_right_frames() -> None:
    app = fast_app()
    steps = [
        (("right",), 1, 129),
        (("left", "left"), 1, 127),
        (("shift+right",), 1, 143),
        (("pagedown",), 1, 127),
        (("pageup",), 1, 143),
        (("home",), 1, 0),
        (("end",), 1, 255),
        (("c",), 1, 128),
        (("down", "right"), 2, 129),
        (("3", "u", "y", "shift+right"), 3, 16),  # the throttle: its own yes first, once asked
        (("up", "shift+left"), 2, 113),
        (("4", "equals_sign", *"42", "enter"), 4, 42),
    ]

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        board = board_of(app)
        for keys, servo, value in steps:
            start = cursor_now(app)
            for opener, dialog in (("equals_sign", ValueEntry), ("u", UnlockConfirm)):
                if opener in keys:
                    at = keys.index(opener) + 1
                    await open_dialog(pilot, dialog, *keys[:at])
                    keys = keys[at:]
            await pilot.press(*keys)
            await until(
                pilot,
                lambda s=servo, v=value: board.commanded[s - 1] == v,
                f"board servo {servo} at {value} after {keys}",
            )
            assert SetServo(servo, value) in sent_writes(app, start), keys
            slider = app.query_one(f"#servo-{servo}", ServoSlider)
            await until(pilot, lambda s=slider, v=value: s.acknowledged == v, "echo on the slider")
            assert f"{value:3d}" in slider.render().plain

    drive(app, scenario)


def test_value_entry_refuses_bad_text_in_one_line() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        for text, reason in (
            ("300", "must be 0-255, got 300"),
            ("abc", "got 'abc'"),
            ("99deg", "outside"),
        ):
            await open_dialog(pilot, ValueEntry, "equals_sign")
            await pilot.press(*text, "enter")
            assert isinstance(app.screen, ValueEntry), text
            error = str(app.screen.query_one("#entry-error").content)
            assert reason in error and "\n" not in error, text
            await pilot.press("escape")
            assert not isinstance(app.screen, ValueEntry)
        assert app.client.snapshot().servos[0].commanded == app.config.failsafe[0]

    drive(app, scenario)


def test_stop_from_a_dialog_sends_failsafe_disarms_and_closes_it() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        board = board_of(app)
        main = app.screen
        for dialog_key, typed, dialog in (
            ("equals_sign", "200", ValueEntry),
            ("question_mark", "", HelpScreen),
            ("o", "", SwitchConfirm),  # armed: another port is asked for first
            ("ctrl+p", "read", CommandPalette),
        ):
            await armed(pilot)
            await pilot.press("end")
            await until(pilot, lambda: board.commanded[0] == 255, "servo 1 at 255")
            await open_dialog(pilot, dialog, dialog_key)
            await pilot.press(*typed)
            await pilot.press("space")
            assert app.screen is main, dialog  # closed, so the main screen shows the result
            await until(pilot, lambda: badge(app, "arm") == "DISARMED", "DISARMED after STOP")
            await until(
                pilot,
                lambda: tuple(board.commanded) == app.config.failsafe,
                "failsafe values on the board",
            )
        # What was typed before STOP is not sent after it, nor refused in the log.
        await pilot.press("enter")
        assert "servo 1 = 200" not in log_text(app.query_one(ErrorLog))
        # STOP also answers the arm question, with no "cancelled" note.
        await pilot.press("a")
        assert isinstance(app.screen, ArmConfirm)
        await pilot.press("space")
        assert app.screen is main
        assert app.client.snapshot().arm is ArmState.DISARMED
        assert "arming cancelled" not in log_text(app.query_one(ErrorLog))

    drive(app, scenario)


def test_quit_while_armed_sends_failsafe_first() -> None:
    app = fast_app()
    seen: dict[str, Any] = {}

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        board = app.session.board()
        seen["board"] = board
        assert board is not None
        await pilot.press("home", "down", "end")
        await until(pilot, lambda: tuple(board.commanded[:2]) == (0, 255), "servos moved")
        await pilot.press("q")

    drive(app, scenario)
    assert app.return_code == 0
    assert tuple(seen["board"].commanded) == app.config.failsafe


def test_dialog_footers_list_only_their_keys_and_q_on_help_quits_with_failsafe() -> None:
    app = fast_app()
    seen: dict[str, Any] = {}

    def footer_keys(screen: Screen[Any]) -> list[str]:
        return [key.key for key in screen.query(FooterKey)]

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        main = app.screen
        main_footer = main.query_one(Footer)
        # The armed footer (u to unlock the throttle): its keys after arming's recompose.
        await until(pilot, lambda: "u" in footer_keys(main), "the main footer's armed keys")
        assert main_footer.styles.visibility != "hidden"
        # Selecting servos shows the same keys: the footer is not rebuilt (textual's was,
        # on every focus change, the biggest CPU cost of a key).
        keys = list(main.query(FooterKey))
        await pilot.press("down", "3", "up")
        await until(pilot, lambda: app.screen.focused is app.query_one("#servo-2"), "servo 2")
        await pilot.pause()
        assert list(main.query(FooterKey)) == keys
        board = app.session.board()
        seen["board"] = board
        assert board is not None
        for key, dialog, expected in (
            ("equals_sign", ValueEntry, ["space", "escape"]),
            ("o", SwitchConfirm, ["space", "y", "escape"]),  # armed: asked first
            ("question_mark", HelpScreen, ["space", "escape", "q"]),
        ):
            await open_dialog(pilot, dialog, key)
            await until(pilot, lambda: footer_keys(app.screen), "the dialog's footer")
            assert footer_keys(app.screen) == expected, dialog
            assert main_footer.styles.visibility == "hidden"  # its keys are blocked
            if dialog is not HelpScreen:
                await pilot.press("escape")
                assert app.screen is main
                assert main_footer.styles.visibility == "visible"
        await pilot.press("home")  # on the help screen: scrolls, moves nothing
        await pilot.press("q")

    drive(app, scenario)
    assert app.return_code == 0
    assert tuple(seen["board"].commanded) == app.config.failsafe


def test_a_refresh_between_two_keys_loses_neither() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        board = board_of(app)
        slider = app.query_one("#servo-1", ServoSlider)
        # A loaded machine: a refresh (a poll changed the snapshot) mirrors the servos
        # before the app has taken the first key's Changed, while the client still
        # holds the old value.
        pane = app.query_one(ServoPane)
        slider.action_nudge(-1)
        pane.show(app.client.snapshot())
        slider.action_nudge(-1)
        await until(pilot, lambda: board.commanded[0] == 126, "two steps down, 128 -> 126")

    drive(app, scenario)


def test_a_key_reaches_the_client_in_its_own_handler() -> None:
    """Issue 19: the move is the client's intent before the key's handler returns, not
    after a Changed message has climbed to the app behind a screen update."""
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        slider = app.query_one("#servo-1", ServoSlider)
        slider.action_nudge(+5)  # no await: nothing else has run since
        assert app.client.snapshot().servos[0].commanded == 133
        assert not slider.moving
        await until(pilot, lambda: board_of(app).commanded[0] == 133, "133 on the board")

    drive(app, scenario)


def test_keys_typed_ahead_reach_the_servo_they_were_aimed_at() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        board = board_of(app)
        # As a fast typist or a laggy SSH link delivers them: all queued at once.
        for key in ("down", "pageup", "4", "end", "up", "up", "home"):
            app.post_message(events.Key(key, None))
        await until(
            pilot,
            lambda: tuple(board.commanded) == (128, 0, 0, 255),
            "servo 2 at 0, servo 4 at 255",
        )

    drive(app, scenario)
