"""What the board does reaches the screen: safety pilot, errors, unplug, bad ports."""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

import pytest
from textual.command import CommandPalette
from textual.pilot import Pilot
from textual.widgets import OptionList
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
    sent_writes,
    shown,
    title_count,
    until,
)

import emulator
from fap_console.events import Traffic
from fap_console.protocol import ErrorReply, FastReadReply, FastWrite, SetServo
from fap_console.state import ArmState, ErrorKind
from fap_console.testing import wait_until
from fap_console.tui.screens.confirm import ArmConfirm, SwitchConfirm
from fap_console.tui.screens.ports import PortPicker
from fap_console.tui.screens.value_entry import ValueEntry
from fap_console.tui.widgets.errorlog import ErrorLog
from fap_console.tui.widgets.readback import ReadbackPane
from fap_console.tui.widgets.traffic import TrafficPane

STICKS = (40, 200, 90, 160)
SECOND = "tui-second"
"""A named emulated board to switch to."""


def test_switch_to_safety_pilot_and_back() -> None:
    app = fast_app(emulator=f"baud=0&rc={','.join(map(str, STICKS))}")

    async def scenario(pilot: Pilot[Any]) -> None:
        log = app.query_one(ErrorLog)
        # Disarmed and nothing commanded yet: no value the board holds is known, so no
        # read-back can reveal the switch yet (the note says what will).
        await pilot.press("m")
        await until(pilot, lambda: "after arming or a STOP" in log_text(log), "the disarmed note")
        assert app.session.board().mode == "manual"
        await pilot.press("m")
        await armed(pilot)
        await pilot.press("m")
        await until(pilot, lambda: "answers will show it" in log_text(log), "the armed note")
        await until(pilot, lambda: badge(app, "control") == "SAFETY PILOT", "SAFETY PILOT badge")
        readback = app.query_one(ReadbackPane)
        assert "SAFETY PILOT" in str(readback.border_title)
        # The read-back pane shows the safety pilot's sticks.
        await until(
            pilot,
            lambda: tuple(s.readback for s in app.client.snapshot().servos) == STICKS,
            "stick values read back",
        )
        await until(pilot, lambda: f"{STICKS[0]:3d}" in readback._rows[0]._value.text, "row")
        assert "ARMED, SAFETY PILOT has control" in str(app.query_one("#servos").border_title)
        # Servo keys go to the board, which refuses them: the log says so.
        await pilot.press("right")
        await until(
            pilot,
            lambda: any("servo 1 = 129" in e and "0xFE" in e for e in log.entry_texts),
            "the key's refusal in the log",
        )
        assert title_count(log, ErrorKind.SAFETY_PILOT)
        # Back to the autopilot: the screen learns it from the board's answers.
        await pilot.press("m")
        await until(pilot, lambda: badge(app, "control") == "AUTOPILOT", "AUTOPILOT again")
        assert "AUTOPILOT → SAFETY PILOT" in log_text(log)
        assert "SAFETY PILOT → AUTOPILOT" in log_text(log)
        assert "autopilot" in str(readback.border_title)

    drive(app, scenario)


def test_m_on_a_board_that_is_not_the_builtin_emulator_says_why(tmp_path: Path) -> None:
    app = fast_app("socket://127.0.0.1:1", reconnect=False)

    async def scenario(pilot: Pilot[Any]) -> None:
        await pilot.press("m")
        await until(
            pilot,
            lambda: "built-in emulator only" in log_text(app.query_one(ErrorLog)),
            "explanation in the log",
        )
        assert not app.query_one("#emulator-badge").display

    drive(app, scenario)


def test_errors_reach_the_log_with_counts() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        board = board_of(app)
        log = app.query_one(ErrorLog)
        board.set_fault("garbage", 2)
        # Waited for in words: under load the first garbled reply can be cut by its reply
        # window ("1 byte made no frame"); the next polls' garbage is skipped whole.
        await until(pilot, lambda: "skipped 2 bytes" in log_text(log), "the garbage skipped")
        await until(pilot, lambda: title_count(log, ErrorKind.GARBAGE), "garbage count")
        board.clear_faults()
        # A frame with a bad checksum: the board answers 0xFD (as `fap-console check` does).
        reply = await asyncio.to_thread(app.client.request_raw, bytes([0x00, 0x80, 0x55]))
        assert reply == ErrorReply(0xFD)
        await until(pilot, lambda: title_count(log, ErrorKind.CHECKSUM) == 1, "0xFD count")
        assert "checksum (0xFD)" in log_text(log)
        await until(
            pilot,
            lambda: (
                title_count(log, ErrorKind.GARBAGE)
                == app.client.snapshot().counters.error_count(ErrorKind.GARBAGE)
            ),
            "the title's garbage count to be the client's",
        )
        await pilot.press("ctrl+l")
        await until(pilot, lambda: log_text(log) == "", "log cleared")

    drive(app, scenario)


def test_unplug_and_replug_are_shown_and_leave_it_disarmed() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        board = board_of(app)
        board.unplug()
        await until(pilot, lambda: badge(app, "link") == "DISCONNECTED", "DISCONNECTED badge")
        detail = shown(app.query_one("#mode-detail"))
        # The throttle may still be up: the debt first, then the link's words.
        assert detail.startswith("FAILSAFE OWED: servo 1, 2, 3, 4 not sent yet; ")
        assert "DISCONNECTED (o: pick a port): " in detail and "retrying" in detail
        # Nothing on screen reads as live: read-backs marked old, no round trip.
        readback = app.query_one(ReadbackPane)
        await until(pilot, lambda: "OLD" in str(readback.border_title), "old read-backs")
        assert "RTT -- │ wire --" in app.query_one("#status").render().plain
        assert badge(app, "arm") == "DISARMED"
        log = app.query_one(ErrorLog)
        await until(pilot, lambda: "disconnect 1" in log.title_line.text, "disconnect count")
        board.replug()
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED again")
        assert badge(app, "arm") == "DISARMED"
        assert "link lost" in log_text(log)
        await until(
            pilot,
            lambda: not shown(app.query_one("#mode-detail")).startswith("FAILSAFE OWED"),
            "the debt paid by the board's echoes",
        )
        assert "link back: failsafe sent, confirmed by the board" in log_text(log)

    drive(app, scenario)


def test_bad_port_starts_says_why_and_the_picker_reaches_the_emulator() -> None:
    app = fast_app("/dev/ttyFAP-NO-SUCH-PORT")

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "DISCONNECTED", "DISCONNECTED")
        await until(
            pilot,
            lambda: "no such port /dev/ttyFAP-NO-SUCH-PORT" in shown(app.query_one("#mode-detail")),
            "why, on the mode bar",
        )
        detail = shown(app.query_one("#mode-detail"))
        assert "retrying" in detail and "(o: pick a port)" in detail
        await until(
            pilot, lambda: "o" in [k.key for k in app.screen.query(FooterKey)], "o in the footer"
        )
        # Nothing to arm: refused at once, in one line, with no question first.
        await pilot.press("a")
        assert not isinstance(app.screen, ArmConfirm)
        log = app.query_one(ErrorLog)
        await until(pilot, lambda: "cannot arm" in log_text(log), "the refusal")
        assert log_text(log).count("cannot arm: the link is DISCONNECTED (o: pick a port)") == 1
        with pytest.raises(TimeoutError, match="link DISCONNECTED"):
            await wait_until(app, lambda s: s.link == "CONNECTED", timeout=0.2)
        await pilot.press("o")
        assert isinstance(app.screen, PortPicker)
        options = app.screen.query_one(OptionList)
        assert "built-in emulator" in str(options.get_option_at_index(0).prompt)
        await pilot.press("enter")
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED on the emulator")
        assert app.query_one("#emulator-badge").display
        first = app.session.board()
        assert first is not None
        await armed(pilot)
        await pilot.press("end")
        await until(pilot, lambda: first.commanded[0] == 255, "servo 1 moved")
        # Another port while armed: asked first; y STOPs the old board (its failsafe) and
        # the log says how that went before the new port says anything.
        await open_dialog(pilot, SwitchConfirm, "o")
        await pilot.press("n")
        await until(pilot, lambda: "only y switches while ARMED" in log_text(log), "stayed")
        assert badge(app, "arm") == "ARMED" and first.commanded[0] == 255
        await open_dialog(pilot, SwitchConfirm, "o")
        await pilot.press("y")
        await until(pilot, lambda: isinstance(app.screen, PortPicker), "the port picker")
        assert app.client.snapshot().arm is ArmState.DISARMED  # STOPped before the choice
        await pilot.press("tab")
        await pilot.press(*f"fapemu://{SECOND}?baud=0", "enter")
        await until(pilot, lambda: "switched to fapemu://" in log_text(log), "the switch")
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "the new port CONNECTED")
        assert tuple(first.commanded) == app.config.failsafe
        assert badge(app, "arm") == "DISARMED"
        lines = log.entry_texts
        stopped = next(i for i, t in enumerate(lines) if "(STOP: failsafe confirmed" in t)
        switched = next(i for i, t in enumerate(lines) if "switched to fapemu://" in t)
        connected = max(i for i, t in enumerate(lines) if "link CONNECTED" in t)
        assert stopped < switched < connected, "\n".join(lines)
        times = [line.split(" ", 1)[0] for line in log.entry_texts]
        assert times == sorted(times), "\n".join(log.entry_texts)

    try:
        drive(app, scenario)
    finally:
        emulator.forget_board(SECOND)


def test_port_picker_takes_a_typed_url() -> None:
    name = "tui-picked"
    app = fast_app("/dev/ttyFAP-NO-SUCH-PORT")

    async def scenario(pilot: Pilot[Any]) -> None:
        await open_dialog(pilot, PortPicker, "o")
        await pilot.press("tab")
        await pilot.press(*"foo://x", "enter")
        assert isinstance(app.screen, PortPicker)  # it could never open: said, not tried
        error = shown(app.screen.query_one("#ports-error"))
        assert error.startswith("unknown scheme 'foo': use a device path")
        await pilot.press("ctrl+u", *f"fapemu://{name}?baud=0", "enter")
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        assert f"fapemu://{name}" in shown(app.query_one("#port"))
        assert app.session.board() is emulator.get_board(name)

    try:
        drive(app, scenario)
    finally:
        emulator.forget_board(name)


def test_fast_write_read_once_polling_and_traffic() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        await pilot.press("f")
        status = app.query_one("#status")
        await until(pilot, lambda: "fast write 0x05" in status.render().plain, "fast write on")
        assert app.client.snapshot().fast_write
        start = cursor_now(app)
        await pilot.press("right")
        await until(pilot, lambda: FastWrite((129, 128, 0)) in sent_writes(app, start), "0x05")
        await pilot.press("f", "p")
        await until(pilot, lambda: "poll off" in status.render().plain, "polling off")
        assert not app.client.snapshot().polling
        start = cursor_now(app)
        await pilot.press("r")
        await until(
            pilot,
            lambda: any(
                isinstance(e, Traffic) and isinstance(e.frame, FastReadReply)
                for e in app.client.events_since(start)[1]
            ),
            "a read after r",
        )
        traffic = app.query_one(TrafficPane)
        assert not traffic.display
        await pilot.press("t")
        assert traffic.display
        await until(pilot, lambda: "TX 06 00 00 00 AA" in log_text(traffic), "0x06 in traffic")
        assert "fast read" in log_text(traffic)
        # The pane shows "set servo 1 = 128" since arming: wait for one more, and the write.
        before = log_text(traffic).count("set servo 1 = 128")
        await pilot.press("left")
        await until(pilot, lambda: SetServo(1, 128) in sent_writes(app, start), "the write")
        await until(
            pilot, lambda: log_text(traffic).count("set servo 1 = 128") > before, "decoded write"
        )
        await pilot.press("t")
        assert not traffic.display

    drive(app, scenario)


def test_a_silent_board_shows_no_response_then_recovers() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        board = board_of(app)
        board.set_fault("drop", "all")
        await until(pilot, lambda: badge(app, "link") == "NO RESPONSE", "NO RESPONSE badge")
        detail = shown(app.query_one("#mode-detail"))
        assert "does not answer" in detail and "(o: pick a port)" in detail
        await until(pilot, lambda: badge(app, "control") == "UNKNOWN", "control UNKNOWN")
        await until(
            pilot,
            lambda: "OLD" in str(app.query_one(ReadbackPane).border_title),
            "old read-backs",
        )
        assert "RTT -- (no reply)" in app.query_one("#status").render().plain
        assert "timeout" in app.query_one(ErrorLog).title_line.text
        board.clear_faults()
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED again")

    drive(app, scenario)


def test_a_click_on_a_track_moves_the_servo() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        board = board_of(app)
        slider = app.query_one("#servo-2")
        await pilot.click(slider, offset=(13, 0))
        await until(pilot, lambda: board.commanded[1] == 0, "servo 2 at 0 after a click")
        assert app.screen.focused is slider

    drive(app, scenario)


def test_the_command_palette_runs_console_actions_and_never_moves_a_servo() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        titles = [c.title for c in app.get_system_commands(app.screen)]
        assert len(titles) == len(set(titles)), titles  # one entry per action
        assert titles.count("Quit") == 1
        for textual_own in ("Theme", "Maximize", "Minimize", "Screenshot"):
            assert textual_own not in titles
        assert "Keys" in titles  # ours: the help screen, not textual's panel
        await open_dialog(pilot, CommandPalette, "ctrl+p")
        await pilot.press(*"poll", "enter")
        await until(
            pilot, lambda: not app.client.snapshot().polling, "polling off from the palette"
        )
        await open_dialog(pilot, CommandPalette, "ctrl+p")
        await pilot.press(*"servo3", "enter")
        await until(pilot, lambda: app.screen.focused is app.query_one("#servo-3"), "servo 3")
        # The throttle at 0: no fuzzy match may send it anywhere (a typo once sent 128).
        board = board_of(app)
        for typed in ("soon", "to255"):  # each once matched "Selected servo to ..." first
            await open_dialog(pilot, CommandPalette, "ctrl+p")
            await pilot.press(*typed, "enter")
            if isinstance(app.screen, CommandPalette):
                await pilot.press("escape")
            if isinstance(app.screen, ValueEntry):  # asks for a value, moves nothing
                await pilot.press("escape")
            assert app.screen is app.screen_stack[0], typed
        # Nothing commanded moved (set_servo records a command at once), and the board
        # holds what was acknowledged.
        await wait_until(app, lambda s: all(v.acknowledged == v.commanded for v in s.servos))
        failsafe = app.config.failsafe
        assert tuple(s.commanded for s in app.client.snapshot().servos) == failsafe
        assert tuple(board.commanded) == failsafe

    drive(app, scenario)


def test_the_capture_path_is_logged_in_full_and_kept_for_after_exit() -> None:
    app = fast_app(record=None)  # the default place, under XDG_STATE_HOME
    path = app.client.capture_path
    assert path is not None and path.is_absolute()

    async def scenario(pilot: Pilot[Any]) -> None:
        log = app.query_one(ErrorLog)
        await until(pilot, lambda: f"capture: {path}" in log_text(log), "the full path logged")
        await wait_until(app, lambda s: s.counters.rx_frames > 0)
        await pilot.press("q")

    drive(app, scenario)
    assert app.capture_path == path and path.exists()
    assert app.capture_paths == [path]


def test_another_port_while_a_failsafe_is_owed_closes_the_old_first_and_says_so() -> None:
    """DISARMED by a lost link with the failsafe still owed, then `o`: the old port gets its
    failsafe (or is left owing it) and the log says which before the new port says anything."""
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        log = app.query_one(ErrorLog)
        await armed(pilot)
        board_of(app).unplug()
        await until(pilot, lambda: badge(app, "arm") == "DISARMED", "DISARMED by the loss")
        assert app.client.snapshot().owed, "the failsafe is owed"
        old = app.session.label
        await open_dialog(pilot, PortPicker, "o")
        await pilot.press("tab")
        await pilot.press(*f"fapemu://{SECOND}?baud=0", "enter")
        await until(pilot, lambda: "switched to fapemu://" in log_text(log), "the switch")
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "the new port CONNECTED")
        lines = log.entry_texts
        first = next(i for i, t in enumerate(lines) if f"closing {old} first" in t)
        behind = next(i for i, t in enumerate(lines) if f"on {old}, left behind" in t)
        switched = next(i for i, t in enumerate(lines) if "switched to fapemu://" in t)
        connected = max(i for i, t in enumerate(lines) if "link CONNECTED" in t)
        assert first < behind < switched < connected, "\n".join(lines)
        assert badge(app, "arm") == "DISARMED"

    try:
        drive(app, scenario)
    finally:
        emulator.forget_board(SECOND)
