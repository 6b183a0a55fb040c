"""Small terminals (issue 8): the link, control and arm words are always on screen, the
mode bar never scrolls away, and below the panes' size the console says it is too small
while STOP and q keep working."""

from __future__ import annotations

import asyncio
from typing import Any

import pytest
from replay import ReplayDriver, settle, terminal
from textual.pilot import Pilot
from tui_support import armed, badge, fast_app, until

from fap_console.state import ArmState
from fap_console.tui.app import ConsoleApp
from fap_console.tui.screens.main import MIN_HEIGHT, MIN_WIDTH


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
        await armed(pilot)
        await until(pilot, lambda: badge(app, "control") == "AUTOPILOT", "AUTOPILOT")
        await settle(pilot)
        await _words_on_screen(pilot, "CONNECTED", "AUTOPILOT", "ARMED")
        assert "DISARMED" not in _screen_text(app)
        # The mode bar is the first row, whatever the size.
        assert terminal(app).screen.display[0].split()[0] in ("EMULATOR", "CONNECTED")
        small = size[0] < MIN_WIDTH or size[1] < MIN_HEIGHT
        line = f"terminal too small: {size[0]}x{size[1]}, needs at least"
        assert (line in " ".join(_screen_text(app).split())) == small

    _run(size, scenario)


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
