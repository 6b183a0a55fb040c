"""The console's pre-flight as a new user meets it: keys alone on the quick start's built-in
emulator (drifting sticks), the verdict and the report path on the panel at once, a failed
armed step STOPped before it is repeated, the marker on the step under way, and a report
about the check rather than the session before it."""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from textual.pilot import Pilot
from textual.widget import Widget
from tui_support import badge, drive, fast_app, log_text, until
from waiting import PROCESS_DEADLINE

from fap_console.capture.records import read_capture
from fap_console.preflight import probes
from fap_console.preflight import report as reports
from fap_console.preflight.model import STEPS, Limits
from fap_console.testing import STEADY
from fap_console.tui.app import ConsoleApp, create_app
from fap_console.tui.screens.preflight import MIN_HEIGHT, MIN_WIDTH, PreflightScreen
from fap_console.tui.textual_compat import screen_text

RESTING = "baud=0&rc=128,128,0,128"
DEADLINE = 30.0
"""Seconds for one prompt to be answered and the next to come (a stick takes ~3.5 s)."""


@pytest.fixture(autouse=True)
def _quick(monkeypatch: pytest.MonkeyPatch) -> None:
    # Servos held only briefly; the check's own travel limit and timeout (the emulated hand
    # holds each end of a sweep for SWEEP_DWELL s, so the reads catch the ends); a read's
    # timeout as the suite's deadline (under load the check's thread waits for its turn).
    monkeypatch.setattr(PreflightScreen, "limits", Limits(hold=0.01))
    monkeypatch.setattr(probes, "REQUEST_TIMEOUT", DEADLINE)


async def open_check(pilot: Pilot[Any]) -> PreflightScreen:
    app = pilot.app
    assert isinstance(app, ConsoleApp)
    await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
    await pilot.press("P")
    await until(pilot, lambda: isinstance(app.screen, PreflightScreen), "the pre-flight screen")
    assert isinstance(app.screen, PreflightScreen)
    return app.screen


def drawn(widget: Widget) -> str:
    """What `widget` shows on the terminal, line by line."""
    return "\n".join(widget.render_line(y).text for y in range(widget.size.height))


def the_key_for(screen: PreflightScreen) -> str | None:
    """What a person reading the screen presses, from the prompt and the footer's keys alone."""
    text = " ".join(drawn(screen.query_one("#preflight-prompt")).split())
    if "m flips the switch" in text:
        return "m"
    if "w moves the stick for you" in text:
        return "w"
    if "Repeat this step?" in text:
        return "n"
    if text.rstrip().endswith("[y/n]"):
        return "y"
    if text.rstrip().endswith("press Enter"):
        return "enter"
    return None


async def person_at_the_keys(
    pilot: Pilot[Any], screen: PreflightScreen, done: Callable[[], bool] | None = None
) -> list[tuple[str, str]]:
    """Answer each prompt once, with keys only, until the verdict shows (or `done`); each
    key pressed, with the prompt it answered."""
    pressed: list[tuple[str, str]] = []
    answered = ""
    while screen.verdict is None and not (done is not None and done()):
        prompt = screen.text
        shown = " ".join(drawn(screen.query_one("#preflight-prompt")).split())
        if not shown.startswith(" ".join(prompt.split())[:30]):
            await pilot.pause(0.02)  # the screen has not drawn this prompt yet: read it first
            continue
        key = the_key_for(screen)
        if key is not None and prompt != answered and (screen.keys or key in "mw"):
            answered = prompt
            pressed.append((key, prompt))
            await pilot.press(key)
        await pilot.pause(0.02)
    return pressed


def test_the_quick_start_emulator_s_sticks_rest_while_the_person_reads_a_stick_prompt() -> None:
    """Its sticks drift until a hand takes them; a slow reader's stick 1 drifted up to 90
    counts a second before `w` swept it, and went low before its sweep went high:
    "reversed" for a stick moved the right way (a loaded CI run). At the prompt they rest
    where they were, as a transmitter's do, until `w`."""
    app = create_app(record=False, **STEADY)

    async def scenario(pilot: Pilot[Any]) -> None:
        screen = await open_check(pilot)
        board = app.session.board()
        assert board is not None
        assert board.status()["rc"] is None  # drifting: the quick start's demo
        await person_at_the_keys(pilot, screen, lambda: screen.cue.startswith("stick "))
        assert screen.verdict is None, screen.text
        held = board.status()["rc"]
        assert held is not None, "the sticks still drift at the stick prompt"
        assert board.sticks == tuple(held)
        await pilot.press("space")  # STOP: the check ends at the failsafe

    drive(app, scenario)


def test_a_new_user_passes_the_check_on_the_quick_start_emulator_with_keys_alone() -> None:
    """The README's words: `P`, then Enter, `m`, `w`, `y` as the screen asks. The quick
    start's emulator (9600 baud, sticks drifting until a hand takes them): every step PASSes."""
    app = create_app(record=False, **STEADY)  # the built-in emulator as `fap-console` starts it

    async def scenario(pilot: Pilot[Any]) -> None:
        screen = await open_check(pilot)
        answers = await person_at_the_keys(pilot, screen)
        keys = [key for key, _ in answers]
        found = "\n".join(f"{s.name} {s.result}: {s.summary}" for s in screen.results.values())
        assert screen.verdict == "PASS", f"keys {keys}\n{found}"
        assert [screen.results[n].result for n in STEPS] == ["PASS"] * 5
        assert set(keys) == {"enter", "m", "w", "y"}
        # Each stick moved by its key, none by the test: four, and one more for each stick
        # the check asked for once more (a loaded machine's first read can miss an end).
        again = [p for key, p in answers if key == "w" and "once more" in p]
        assert keys.count("w") == 4 + len(again), answers
        await until(pilot, lambda: screen.report_path is not None, "the report's path")
        report = json.loads(screen.report_path.with_name("report.json").read_text())  # type: ignore[union-attr]
        channels = report["steps"][2]["channels"]
        assert [c["centre"] for c in channels] == [128, 128, 0, 128]
        assert [c["coupled"] for c in channels] == [[], [], [], []]
        assert "failsafe = 0  # throttle" in report["suggested_config"]
        assert app.client.snapshot().arm.value == "DISARMED"

    drive(app, scenario)


def test_the_verdict_and_the_report_path_show_on_the_panel_while_the_plot_is_drawn(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    drawing = threading.Event()
    go_on = threading.Event()
    real = reports.add_plot

    def slow_plot(report: Any, folder: Path) -> None:
        drawing.set()
        go_on.wait(DEADLINE)  # the plot takes seconds: the panel must not wait for it
        real(report, folder)

    monkeypatch.setattr(reports, "add_plot", slow_plot)
    app = fast_app(emulator=RESTING)

    async def scenario(pilot: Pilot[Any]) -> None:
        screen = await open_check(pilot)
        await skip_all_but_the_link(pilot, screen)
        await until(pilot, drawing.is_set, "the plot being drawn")
        prompt = screen.query_one("#preflight-prompt")

        def path_shown() -> bool:  # wrapped anywhere; the panel grows at the next layout
            return f"report:{screen.report_path}" in "".join(drawn(prompt).split())

        await until(pilot, lambda: screen.report_path is not None and path_shown(), "the path")
        shown = drawn(prompt)
        assert shown.startswith("Pre-flight INCOMPLETE. STOP: failsafe confirmed by the board.")
        assert "(drawing its plot...)" in shown
        word = [s for s in prompt.render_line(0) if s.text == "INCOMPLETE"]
        assert word and word[0].style is not None and word[0].style.bold, "verdict not coloured"
        assert screen.report_path is not None and screen.report_path.is_file()
        go_on.set()
        await until(pilot, lambda: "drawing" not in screen.text, "the plot drawn", PROCESS_DEADLINE)

    try:
        drive(app, scenario)
    finally:
        go_on.set()


def test_a_failed_armed_step_stops_before_it_asks_and_keeps_its_marker() -> None:
    """The person says servo 1 did not move: the servos step FAILs while armed. The console
    STOPs (DISARMED) before it asks to repeat, the marker stays on servos, and y arms again
    without a second arming question."""
    app = fast_app(emulator=RESTING)

    async def scenario(pilot: Pilot[Any]) -> None:
        screen = await servos_armed(pilot)
        await answer_until(pilot, screen, "Did servo 1")
        await pilot.press("n")
        await answer_until(pilot, screen, "Repeat this step?")
        assert screen.current == "servos" and screen.results["servos"].result == "FAIL"
        assert screen.results["servos"].summary == (
            "servo 1 (rudder): the person says: did not move freely or the right way"
        )
        assert app.client.snapshot().arm.value == "DISARMED"
        assert screen.text.startswith("servos: FAIL, so STOP: failsafe confirmed by the board")
        assert drawn(screen.query_one("#step-servos")).startswith("> servos")
        await pilot.press("y")
        await until(pilot, lambda: app.client.snapshot().arm.value == "ARMED", "armed again")
        assert "Arm?" not in screen.text  # the y to repeating it was the consent
        await until(pilot, lambda: "servos" not in screen.results, "the step running again")
        assert screen.current == "servos"
        await answer_until(pilot, screen, "Did servo 1")
        await pilot.press("n")
        await answer_until(pilot, screen, "Repeat this step?")
        await pilot.press("n")
        await until(pilot, lambda: screen.current == "failsafe", "the next step")

    drive(app, scenario)


def test_a_failed_armed_step_is_not_repeated_while_its_failsafe_is_owed() -> None:
    """servo 1's echo carries another value, so its failsafe is never confirmed: after the
    STOP it stays owed, and repeating (arming again) would wait behind it. The console says
    so and goes on to the next step, whose reads are still answered."""
    app = fast_app(emulator=RESTING + "&bad_echo=1")

    async def scenario(pilot: Pilot[Any]) -> None:
        screen = await servos_armed(pilot)
        await answer_until(pilot, screen, "cannot run again")
        assert screen.results["servos"].result == "FAIL"
        assert app.client.snapshot().arm.value == "DISARMED"
        assert "FAILSAFE OWED: servo 1 not confirmed" in screen.text, screen.text
        assert "Repeat" not in screen.text
        await pilot.press("enter")
        await until(pilot, lambda: screen.current == "failsafe", "the next step")

    drive(app, scenario)


async def servos_armed(pilot: Pilot[Any]) -> PreflightScreen:
    """The check with its switch and sticks steps skipped, armed for the servos step."""
    screen = await open_check(pilot)
    for name in ("switch", "sticks"):
        await skip(pilot, screen, name)
    await until(pilot, lambda: "Next, servos" in screen.text and screen.keys, "servos next")
    await pilot.press("enter")
    await until(pilot, lambda: "Arm?" in screen.text and screen.keys, "the arming question")
    await pilot.press("y")
    return screen


async def skip(pilot: Pilot[Any], screen: PreflightScreen, name: str) -> None:
    await until(pilot, lambda: f"Next, {name} " in screen.text and screen.keys, f"{name} next")
    await pilot.press("s")
    await until(pilot, lambda: name in screen.results, f"{name} skipped")


async def skip_all_but_the_link(pilot: Pilot[Any], screen: PreflightScreen) -> None:
    for name in STEPS[1:]:
        await skip(pilot, screen, name)


async def answer_until(pilot: Pilot[Any], screen: PreflightScreen, text: str) -> None:
    """y to every servo question until one containing `text` is asked."""
    seen = ""
    while True:
        await until(
            pilot, lambda seen=seen: screen.keys and screen.text != seen, "a question", DEADLINE
        )
        if text in screen.text:
            return
        seen = screen.text
        await pilot.press("y")


def test_the_report_is_about_the_check_not_the_session_before_it(tmp_path: Path) -> None:
    capture = tmp_path / "session.jsonl"
    app = fast_app(emulator=RESTING, record=str(capture))

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        await until(pilot, lambda: sum(1 for _ in read_capture(capture)) > 50, "a session")
        screen = await open_check(pilot)
        await skip_all_but_the_link(pilot, screen)
        await until(pilot, lambda: screen.report_path is not None, "the report")
        # The plot is drawn by a process of its own (matplotlib): its own deadline.
        done = lambda: "drawing" not in screen.text  # noqa: E731
        await until(pilot, done, "the report's plot", PROCESS_DEADLINE)
        assert screen.report_path is not None
        folder = screen.report_path.parent
        report = json.loads((folder / "report.json").read_text())
        assert report["capture"] == str(folder / "capture.jsonl")
        mine = list(read_capture(folder / "capture.jsonl"))
        session = list(read_capture(capture))
        started = min(r.t for r in mine)
        assert mine and len(mine) < len(session)
        assert any(r.t < started for r in session), "the session before the check is left out"
        # The slice opens with the link's state (port, baud), stamped when the check began.
        assert mine[0].extra.get("note") == "link" and mine[0].extra.get("port")
        assert (folder / "plot.png").is_file()

    drive(app, scenario)


def test_the_emulators_keys_wait_for_their_prompt() -> None:
    """m or w pressed when the check does not ask for them changes nothing (the switch
    flipped mid-stick would read as the stick moving), and the log says why."""
    app = fast_app(emulator=RESTING)

    async def scenario(pilot: Pilot[Any]) -> None:
        screen = await open_check(pilot)
        await until(pilot, lambda: "Next, switch" in screen.text and screen.keys, "a question")
        board = app.session.board()
        assert board is not None
        await pilot.press("m", "w")
        await until(pilot, lambda: "not now: the pre-flight says" in log_text(app._errorlog), "no")
        assert str(board.mode) == "auto" and board.sticks == (128, 128, 0, 128)
        await pilot.press("enter")
        await until(pilot, lambda: "switch to MANUAL now" in screen.text, "the switch prompt")
        await pilot.press("m")
        await until(pilot, lambda: str(board.mode) == "manual", "m, now that it is asked for")

    drive(app, scenario)


def squeezed(text: str) -> str:
    """`text` with no white space: wrapped at any width, it reads the same."""
    return "".join(text.split())


def box_text(app: ConsoleApp) -> str:
    """What the check's box shows, its borders left out, squeezed."""
    return squeezed("".join(row.strip("│╭╮╰╯─ ") for row in screen_text(app).splitlines()))


@pytest.mark.parametrize("size", [(MIN_WIDTH, MIN_HEIGHT), (80, 24)], ids=str)
def test_at_the_least_size_each_prompt_shows_whole_and_only_a_wait_a_countdown(
    size: tuple[int, int],
) -> None:
    """Issue 20 item 5 at the pre-flight's own minimum (the audit, at 40x12: the switch's
    prompt took 4 lines and pushed `waiting for MANUAL: N s left` off the box, the sticks
    line was cut before `· N s left`, the verdict's report path was cut); a question
    shows no countdown (the stick's stood still under `Did stick 1 ...? [y/n]`)."""
    app = fast_app(emulator=RESTING)

    async def scenario(pilot: Pilot[Any]) -> None:
        screen = await open_check(pilot)
        answered, waits = "", 0
        while screen.verdict is None:
            prompt = screen.text
            key = the_key_for(screen)
            if key is None or prompt == answered or not (screen.keys or key in "mw"):
                await pilot.pause(0.02)
                continue
            await until(pilot, lambda p=prompt: squeezed(p) in box_text(app), f"all of {prompt!r}")
            if key in "mw":  # a wait: its countdown shows beside its prompt
                await until(pilot, lambda: "sleft" in box_text(app), f"the countdown: {prompt!r}")
                waits += 1
            else:  # a question waits for the person: the last wait's countdown stood still
                await until(pilot, lambda: "sleft" not in box_text(app), f"none: {prompt!r}")
            answered = prompt
            await pilot.press(key)
        assert waits >= 6, "the switch's two waits, the sticks' MANUAL and its four sticks"
        await until(pilot, lambda: screen.report_path is not None, "the report's path")
        path = str(screen.report_path)
        await until(pilot, lambda: squeezed(f"report: {path}") in box_text(app), "the whole path")
        assert squeezed(f"Pre-flight {screen.verdict}.") in box_text(app)

    drive(app, scenario, size=size)
