"""The pre-flight check in the TUI (key P): a pilot test with the built-in emulator as the
person's hands, STOP mid-step, and a snapshot of the screen at each step at 80x24."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
from textual.pilot import Pilot
from tui_support import badge, board_of, drive, fast_app, log_text, until
from waiting import DEADLINE, wait_for

from fap_console.preflight import probes
from fap_console.preflight.model import Limits, StepReport
from fap_console.tui.app import ConsoleApp
from fap_console.tui.screens.preflight import PreflightScreen
from fap_console.tui.textual_compat import screen_text

RESTING = "baud=0&rc=128,128,0,128"
FAILSAFE = (128, 128, 0, 128)


@pytest.fixture(autouse=True)
def _quick(monkeypatch: pytest.MonkeyPatch) -> None:
    # Servos held only briefly. A person keeps the check's own time to act (the timeout
    # only ends a wait nobody answers): the scripted one reacts late on a loaded machine
    # (a key press waits for the app to look idle), and a sweep and a rest take 3.4 s.
    monkeypatch.setattr(PreflightScreen, "limits", Limits(hold=0.01))
    # Likewise a read's 0.5 s timeout: the emulator here answers at once, but under load
    # the check's thread waited longer than that for its turn ("no answer to SetServo").
    monkeypatch.setattr(probes, "REQUEST_TIMEOUT", DEADLINE)


async def open_check(pilot: Pilot[Any]) -> PreflightScreen:
    app = pilot.app
    assert isinstance(app, ConsoleApp)
    await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
    await pilot.press("P")
    await until(pilot, lambda: isinstance(app.screen, PreflightScreen), "the pre-flight screen")
    assert isinstance(app.screen, PreflightScreen)
    return app.screen


async def person(pilot: Pilot[Any], screen: PreflightScreen, until_text: str = "") -> None:
    """Do what each prompt asks, with the emulated board's switch and sticks, until the
    check ends (or a prompt contains `until_text`)."""
    app = pilot.app
    assert isinstance(app, ConsoleApp)
    board = board_of(app)
    seen: tuple[str, str] = ("", "")
    while screen.report_path is None:
        prompt = (screen.text, screen.keys)
        if prompt != seen and prompt[0]:
            seen = prompt
            text, keys = prompt
            if until_text and until_text in text:
                return
            if "switch to MANUAL" in text:
                board.set_mode("manual")
            elif "switch to AUTO" in text:
                board.set_mode("auto")
            elif m := re.search(r"Move stick (\d)", text):
                board.sweep_stick(int(m.group(1)))
            elif "Repeat" in text and keys:
                await pilot.press("n")
            elif "high end first" in text and keys:
                # Unsure: on a loaded machine the first samples can miss the sweep's rise,
                # and these tests are about the flow (reversal: test_sticks_analysis.py).
                await pilot.press("enter")
            elif text.endswith("[y/n]") and keys:
                await pilot.press("y")
            elif text.endswith("press Enter") and keys:
                await pilot.press("enter")
        await pilot.pause(0.02)


def report_at(line: str) -> dict[str, Any]:
    path = Path(line.rsplit("report: ", 1)[1].strip())
    return json.loads(path.with_name("report.json").read_text())


def test_the_whole_check_passes_in_the_console() -> None:
    app = fast_app(emulator=RESTING)

    async def scenario(pilot: Pilot[Any]) -> None:
        screen = await open_check(pilot)
        await person(pilot, screen)
        assert [(n, s.result) for n, s in screen.results.items()] == [
            (n, "PASS") for n in ("link", "switch", "sticks", "servos", "failsafe")
        ]
        assert "Pre-flight PASS" in screen.text and str(screen.report_path) in screen.text

        def notes() -> list[str]:
            return [line for line in log_text(app._errorlog).splitlines() if "report: " in line]

        await until(pilot, notes, "the report's line in the log (its plot drawn)")
        report = report_at(notes()[-1])
        assert report["result"] == "PASS"
        assert [c["centre"] for c in report["steps"][2]["channels"]] == list(FAILSAFE)
        board = app.session.board()
        assert board is not None and board.commanded == FAILSAFE
        assert app.client.snapshot().arm.value == "DISARMED"
        await pilot.press("escape")
        await until(pilot, lambda: not isinstance(app.screen, PreflightScreen), "screen closed")

    drive(app, scenario)


@pytest.mark.parametrize(
    ("cue", "key"),
    [("switch to MANUAL", "space"), ("switch to MANUAL", "escape"), ("Did servo 2", "space")],
)
def test_stop_mid_step_ends_at_the_failsafe_with_a_partial_report(cue: str, key: str) -> None:
    """STOP (space), or escape leaving a running check, ends it with one STOP: the run
    reports how the console's STOP went instead of sending a second failsafe."""
    app = fast_app(emulator=RESTING)

    async def scenario(pilot: Pilot[Any]) -> None:
        screen = await open_check(pilot)
        await person(pilot, screen, until_text=cue)
        before = log_text(app._errorlog)
        await pilot.press(key)
        await until(pilot, lambda: not isinstance(app.screen, PreflightScreen), "screen closed")

        def noted() -> list[str]:
            return [line for line in log_text(app._errorlog).splitlines() if "report: " in line]

        await until(pilot, noted, "the partial report's line in the log")
        report = report_at(noted()[-1])
        steps = "\n".join(f"{s['name']} {s['result']}: {s['summary']}" for s in report["steps"])
        assert "pre-flight INCOMPLETE (STOP): report: " in noted()[-1], steps
        assert report["complete"] is False and report["interrupted"] == "STOP"
        assert report["failsafe"] == "STOP: failsafe confirmed by the board"
        after = log_text(app._errorlog)[len(before) :]
        assert after.count("(STOP: sending failsafe values)") == 1, after
        assert after.count("(STOP: failsafe confirmed by the board)") == 1, after
        board = app.session.board()
        assert board is not None and board.commanded == FAILSAFE
        assert app.client.snapshot().arm.value == "DISARMED"

    drive(app, scenario)


def test_the_palette_and_p_open_the_same_check() -> None:
    app = fast_app(emulator=RESTING)

    async def scenario(pilot: Pilot[Any]) -> None:
        assert isinstance(app, ConsoleApp)
        titles = [c.title for c in app.get_system_commands(app.screen)]
        assert "Pre-flight check" in titles
        screen = await open_check(pilot)
        await until(pilot, lambda: screen.keys, "the first question")
        assert "press Enter" in screen.text

    drive(app, scenario)


# -- snapshots: the screen as each step shows it --------------------------------------------

DONE = {
    "link": StepReport("link", "PASS", "board answers, round trip 7.3 ms, 4 checks pass"),
    "switch": StepReport(
        "switch", "PASS", "takeover seen 412 ms after the prompt, 4/4 refused; AUTO again "
        "after 380 ms, 4/4 echoed"
    ),
    "sticks": StepReport(
        "sticks", "FAIL", "stick 4: travel 60-190 is 51% of 0-255 (needs 90%)"
    ),
    "servos": StepReport("servos", "PASS", "4 servos echoed and confirmed by the person"),
}  # fmt: skip
AT = {
    "link": ("", "", "", ""),
    "switch": (
        "Flip the safety pilot's switch to MANUAL now", "", "waiting for MANUAL: 28 s left",
        "mode manual",
    ),
    "sticks": (
        "Move stick 2 (elevator) through its full travel and back, then let it go",
        "",
        "stick 2 (elevator): now 201, min 0, max 255 · 27 s left",
        "stick 2 sweep 128",
    ),
    "servos": (
        "Servo 3 (throttle) has failsafe 0 (a motor or a release?): run it low, centre, high "
        "and back? [y/n]",
        "yn",
        "",
        "",
    ),
    "failsafe": ("", "", "", ""),
}  # fmt: skip
"""What each step shows: its prompt, the keys it takes, the live line, what it asks of the
hands (the built-in emulator offers a key for it)."""


def shown_at(name: str) -> Any:
    async def scenario(pilot: Pilot[Any]) -> None:
        app = pilot.app
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")  # type: ignore[arg-type]
        screen = PreflightScreen(autostart=False)
        await app.push_screen(screen)
        for done in DONE.values():
            if done.name == name:
                break
            screen.step_begin(done.name)
            screen.step_done(done)
        screen.step_begin(name)
        text, keys, live, cue = AT[name]
        screen.prompt(text, keys, cue)
        screen.live(live)
        await pilot.pause()

    return scenario


@pytest.mark.parametrize("name", list(AT))
def test_snapshot_of_each_step(snap_compare: Any, name: str) -> None:
    from test_tui_snapshots import snap_app

    assert snap_compare(snap_app(), run_before=shown_at(name), terminal_size=(80, 24))


def test_quitting_mid_check_writes_a_partial_report_that_says_so(
    _isolated_state_dir: Path,
) -> None:
    app = fast_app(emulator=RESTING)

    async def scenario(pilot: Pilot[Any]) -> None:
        screen = await open_check(pilot)
        await person(pilot, screen, until_text="switch to MANUAL")
        await pilot.press("q")

    drive(app, scenario)
    found = wait_for(
        lambda: list((_isolated_state_dir / "fap-console" / "preflight").glob("*/report.json")),
        "the partial report after quitting",
    )
    report = json.loads(found[0].read_text())
    assert report["interrupted"] == "the console quit" and report["complete"] is False


def test_a_long_fail_reason_shows_whole_where_the_box_has_room() -> None:
    """At 80x24 the step table took at most 40% of the box: a sticks FAIL naming each
    stick's trouble was cut, under a scrollbar, above ten empty rows (issue 20's audit)."""
    reason = "; ".join(
        f"stick {n}: rests at {r} of 0-255, far from its centre 128 (more than 10% of travel)"
        for n, r in ((1, 83), (2, 32), (4, 207))
    )
    from test_tui_snapshots import snap_app

    app = snap_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        screen = PreflightScreen(autostart=False)
        await app.push_screen(screen)
        for done in (DONE["link"], DONE["switch"], StepReport("sticks", "FAIL", reason)):
            screen.step_begin(done.name)
            screen.step_done(done)
        screen.step_begin("servos")
        screen.prompt(*AT["servos"][:2])
        await pilot.pause()
        shown = "".join("".join(row.strip("│ ").split()) for row in screen_text(app).splitlines())
        assert "".join(reason.split()) in shown, screen_text(app)
        assert "".join(AT["servos"][0].split()) in shown

    drive(app, scenario, size=(80, 24))
