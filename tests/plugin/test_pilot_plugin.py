"""The pytest plugin users build pilot tests on: its entry point, its fixtures, settle, fast keys.

These tests use the fixtures as a user's test does: pytest loads the plugin from the
installed package's `pytest11` entry point, nothing here imports it.
"""

from __future__ import annotations

import dataclasses
import re
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

import pytest
from textual.pilot import Pilot

from fap_console.config import ConsoleConfig, ServoConfig
from fap_console.state import Snapshot
from fap_console.testing import SNAPSHOT_FIELDS, PilotConsole
from fap_console.tui.textual_compat import IDLE_WINDOW, idle_waits

README = (Path(__file__).resolve().parents[2] / "README.md").read_text(encoding="utf-8")


def test_the_plugin_is_a_pytest11_entry_point_that_pytest_loaded(
    pytestconfig: pytest.Config,
) -> None:
    (point,) = [e for e in entry_points(group="pytest11") if e.name == "fap_console"]
    assert point.value == "fap_console.pytest_plugin"
    plugin = pytestconfig.pluginmanager.get_plugin("fap_console")
    assert plugin is not None and plugin.__name__ == "fap_console.pytest_plugin"


def test_the_console_runs_on_its_own_fresh_board(fap_console: PilotConsole, fap_board) -> None:
    assert fap_console.board is fap_board
    assert fap_board.request_mark() == 0 and not fap_board.status()["connected"]
    assert fap_console.app.session.board() is fap_board  # the board the console talks to
    seen: list[int] = []

    async def scenario(pilot: Pilot[Any]) -> None:
        await fap_console.wait_until(lambda s: s.link == "CONNECTED")
        await pilot.press("a")
        await fap_console.asked()
        await pilot.press("y")
        await fap_console.wait_until(lambda s: s.arm == "ARMED")
        mark = fap_board.request_mark()
        await pilot.press("end")
        await fap_console.wait_until(lambda s: s.servos[0].acknowledged == 255)
        seen.append(fap_board.commanded[0])
        assert bytes([0x00, 0xFF, 0xAA]) in fap_board.requests(mark)

    fap_console.run(scenario)
    assert seen == [255]
    # The run closed the console: STOP's failsafe went to the board first.
    assert fap_board.commanded == (128, 128, 0, 128)
    assert fap_console.snapshot().capture_path is not None


def test_key_presses_are_fast_inside_run_and_textual_is_stock_again_after(
    fap_console: PilotConsole,
) -> None:
    stock = idle_waits()
    inside: list[tuple[float, float] | None] = []

    async def scenario(pilot: Pilot[Any]) -> None:
        inside.append(idle_waits())

    fap_console.run(scenario)
    assert inside == [(IDLE_WINDOW, IDLE_WINDOW)]
    assert idle_waits() == stock and stock != inside[0]


def test_fast_keys_fixture_for_an_app_of_ones_own(fap_fast_keys: None) -> None:
    assert idle_waits() == (IDLE_WINDOW, IDLE_WINDOW)


def _readback_on_screen(text: str, servo: int) -> int:
    """The read-back value the screen's read-back pane shows for `servo`."""
    pane = text.split("Board read-back", 1)[1]
    match = re.search(rf"^ {servo} \S+ +(\d+) ", pane, re.M)
    assert match, pane
    return int(match.group(1))


class TestSettleWhileTheStateMoves:
    """In MANUAL the safety pilot's sticks drift and every poll brings new read-backs."""

    @pytest.fixture
    def fap_emulator_options(self) -> str:
        return "baud=0&mode=manual"

    def test_settle_returns_the_state_the_screen_shows(self, fap_console: PilotConsole) -> None:
        shown: list[tuple[int | None, int]] = []

        async def scenario(pilot: Pilot[Any]) -> None:
            snap = await fap_console.wait_until(lambda s: s.servos[0].readback is not None)
            for _ in range(3):
                previous = snap.servos[0].readback
                # The state moves on by itself; settle catches the screen up with it.
                await fap_console.wait_until(lambda s, p=previous: s.servos[0].readback != p)
                snap = await fap_console.settle()
                # Unless the client moved on since (its link thread runs on: a loaded CI run
                # once saw a new event land between settle's look and this one).
                assert (
                    fap_console.app.shows(snap) or fap_console.app.client.snapshot().seq != snap.seq
                )
                value = _readback_on_screen(fap_console.screen_text(), 1)
                shown.append((snap.servos[0].readback, value))

        fap_console.run(scenario)
        assert len(shown) == 3
        assert all(state == screen for state, screen in shown), shown
        assert len({state for state, _ in shown}) > 1  # it did move


class TestOverridingTheConfig:
    @pytest.fixture
    def fap_config(self) -> ConsoleConfig:
        servos = ConsoleConfig().servos
        return ConsoleConfig(servos=(ServoConfig("yaw"), *servos[1:]))

    def test_the_console_starts_with_the_overridden_config(self, fap_console: PilotConsole) -> None:
        async def scenario(pilot: Pilot[Any]) -> None:
            await fap_console.wait_until(lambda s: s.link == "CONNECTED")
            await fap_console.settle()
            assert " 1 yaw " in fap_console.screen_text()

        fap_console.run(scenario)
        assert fap_console.snapshot().servos[0].name == "yaw"


def test_the_readme_documents_every_snapshot_field_a_test_may_read() -> None:
    table = README.split("<!-- readme:snapshot-fields -->", 1)[1].split("\n\n", 1)[0]
    named = [
        name for row in table.splitlines()[2:] for name in re.findall(r"`(\w+)`", row.split("|")[1])
    ]
    assert named == list(SNAPSHOT_FIELDS)
    fields = {f.name for f in dataclasses.fields(Snapshot)}
    assert set(named) <= fields
