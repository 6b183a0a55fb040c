"""Small terminals (issue 8): the link, control and arm words are always on screen, the
mode bar never scrolls away, and below the panes' size the console says it is too small
while STOP and q keep working."""

from __future__ import annotations

import asyncio
from typing import Any

import pytest
from replay import ReplayDriver, settle, terminal
from textual.pilot import Pilot
from tui_support import armed, badge, cursor_now, fast_app, log_text, sent_writes, until

from fap_console.protocol import SetServo
from fap_console.state import ArmState
from fap_console.tui.app import ConsoleApp
from fap_console.tui.screens.main import MIN_HEIGHT, MIN_WIDTH
from fap_console.tui.widgets.errorlog import ErrorLog


def _run(size: tuple[int, int], scenario: Any) -> None:
    """Run headless but with the real terminal output fed to pyte (what a user sees)."""
    app = fast_app()
    app.driver_class = ReplayDriver

    async def main() -> None:
        async with app.run_test(headless=False, size=size) as pilot:
            await scenario(pilot)

    asyncio.run(main())


def _screen_text(app: ConsoleApp) -> str:
    return "\n".join(terminal(app).screen.display)


async def _words_on_screen(pilot: Pilot[Any], *words: str) -> None:
    """Wait until every word is on the emulated terminal (fails naming the screen)."""
    app = pilot.app
    try:
        await until(pilot, lambda: all(w in _screen_text(app) for w in words), f"{words}")
    except AssertionError:
        raise AssertionError(f"{words} not all on the terminal:\n{_screen_text(app)}") from None


@pytest.mark.parametrize("size", [(40, 12), (80, 14), (39, 40), (200, 60)])
def test_state_words_on_screen_disarmed_and_armed(size: tuple[int, int]) -> None:
    async def scenario(pilot: Pilot[Any]) -> None:
        app = pilot.app
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        await settle(pilot)
        await _words_on_screen(pilot, "CONNECTED", "DISARMED")
        small = size[0] < MIN_WIDTH or size[1] < MIN_HEIGHT
        if small:  # no key arms there: arm where the question shows, then come back
            await resized(pilot, 80, 24)
        await armed(pilot)
        if small:
            await resized(pilot, *size)
        await until(pilot, lambda: badge(app, "control") == "AUTOPILOT", "AUTOPILOT")
        await settle(pilot)
        await _words_on_screen(pilot, "CONNECTED", "AUTOPILOT", "ARMED")
        assert "DISARMED" not in _screen_text(app)
        # The mode bar is the first row, whatever the size.
        assert terminal(app).screen.display[0].split()[0] in ("EMULATOR", "CONNECTED")
        line = f"terminal too small: {size[0]}x{size[1]}, needs at least"
        assert (line in " ".join(_screen_text(app).split())) == small

    _run(size, scenario)


async def resized(pilot: Pilot[Any], width: int, height: int) -> None:
    terminal(pilot.app).resize(width, height)
    await pilot.resize_terminal(width, height)
    await settle(pilot)


def test_keys_that_move_or_arm_do_nothing_when_too_small() -> None:
    """At 40x12 no servo, value or question is on the screen: arrows, `=`, a servo's
    number and `a` did move servo 1 and disarm, blind. They do nothing, the line says
    which keys act, and the log why (seen once the terminal is larger)."""

    async def scenario(pilot: Pilot[Any]) -> None:
        app = pilot.app
        assert isinstance(app, ConsoleApp)
        await armed(pilot)
        await resized(pilot, 40, 12)
        await _words_on_screen(pilot, "terminal too small", "(space STOPs, q quits)")
        before = [servo.commanded for servo in app.client.snapshot().servos]
        mark = cursor_now(app)
        await pilot.press("right", "right", "2", "equals_sign", "9", "enter", "a", "y")
        await resized(pilot, 80, 24)
        await _words_on_screen(pilot, "Servos: ARMED")
        assert app.client.snapshot().arm is ArmState.ARMED
        assert len(app.screen_stack) == 1, f"a dialog open: {app.screen}"
        assert [servo.commanded for servo in app.client.snapshot().servos] == before
        _, evs = app.client.events_since(mark)
        # Probes (who has control?) write a servo the value it has: nothing else went out.
        held = dict(enumerate(before, start=1))
        sent = sent_writes(app, mark)
        moved = [f for f in sent if not isinstance(f, SetServo) or held[f.servo] != f.value]
        assert moved == []
        assert "terminal too small (40x12): only space (STOP) and q act" in log_text(
            app.query_one(ErrorLog)
        )

    _run((80, 24), scenario)


@pytest.mark.parametrize("key", ["space", "q"])
def test_stop_and_quit_work_when_too_small(key: str) -> None:
    async def scenario(pilot: Pilot[Any]) -> None:
        app = pilot.app
        assert isinstance(app, ConsoleApp)
        await armed(pilot)
        terminal(app).resize(40, 12)
        await pilot.resize_terminal(40, 12)
        await _words_on_screen(pilot, "terminal too small", "ARMED")
        await pilot.press(key)
        await until(pilot, lambda: app.client.snapshot().arm is ArmState.DISARMED, "disarmed")
        if key == "space":
            await _words_on_screen(pilot, "DISARMED")
            # Back to a size that fits: the panes again, a slider has the keys.
            terminal(app).resize(80, 24)
            await pilot.resize_terminal(80, 24)
            await _words_on_screen(pilot, "Servos: LOCKED while DISARMED")
            assert "terminal too small" not in _screen_text(app)
            assert app.focused is not None
        else:
            await until(pilot, lambda: not app.is_running, "the console quit")

    _run((80, 24), scenario)


@pytest.mark.parametrize("keys", [["end"], ["pagedown"] * 3, ["end", "home", "end"]])
def test_the_help_scrolls_to_its_last_row_at_80x24(keys: list[str]) -> None:
    """At 80x24 the help's last rows (the screen keys, the marks) are below the fold, and
    only up and down scrolled it (a line a press): page down and end did nothing."""

    async def scenario(pilot: Pilot[Any]) -> None:
        app = pilot.app
        await pilot.press("question_mark")
        await _words_on_screen(pilot, "Keys (escape closes)")
        assert "Marks" not in _screen_text(app)  # below the fold: something to scroll to
        await pilot.press(*keys)
        await _words_on_screen(pilot, "Marks", "old read-back")

    _run((80, 24), scenario)
