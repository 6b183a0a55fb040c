"""pytest fixtures for pilot tests of the console on its emulator (the `pytest11` entry point).

pytest loads this in every run where fap-console is installed; it adds fixtures
and nothing else (no hooks, no options, nothing applied to tests that do not
ask for a fixture), and imports the console only when a fixture is used.

    fap_console            a PilotConsole (fap_console.testing) on fap_board: .app, .board,
                           .run(scenario), .wait_until(predicate), .settle(), .snapshot()
    fap_board              a fresh emulated board (emulator.Board), its own for the test
    fap_fast_keys          Pilot.press without textual's idle waits, for an app of your own
    fap_config             the ConsoleConfig fap_console starts with (override it)
    fap_emulator_options   the board's fapemu:// options (override it; default "baud=0")
"""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import pytest

if TYPE_CHECKING:
    from emulator import Board

    from .config import ConsoleConfig
    from .testing import PilotConsole


@pytest.fixture
def fap_emulator_options() -> str:
    """The emulated board's options, as in `fapemu://?OPTIONS` (they apply on its first
    open): "baud=0" answers at once; e.g. "baud=0&mode=manual&rc=128,128,0,128"."""
    return "baud=0"


@pytest.fixture
def fap_config() -> ConsoleConfig:
    """The console's configuration (servo names, ranges, failsafe values): the defaults."""
    from .config import ConsoleConfig

    return ConsoleConfig()


@pytest.fixture
def fap_board() -> Iterator[Board]:
    """A fresh emulated board no other test shares, forgotten after the test.

    What a test may use of it: `commanded` (the values it holds), `outputs` (what its
    servos are driven to), `requests(since)` and `request_mark()` (the frames it was
    sent), `mode` and `set_mode("manual")` (the safety pilot's switch), `sticks`,
    `set_rc(values)` and `move_stick(channel, value)` (the sticks), `set_fault(name,
    value)`, `unplug()` and `replug()`, and `status()` (all of it, as a dict).
    """
    import emulator

    from .link.ports import register_emulator

    register_emulator()
    name = f"pilot-{uuid.uuid4().hex[:12]}"
    board = emulator.get_board(name)
    yield board
    emulator.forget_board(name)


@pytest.fixture
def fap_fast_keys() -> Iterator[None]:
    """Key presses in `app.run_test()` without textual's ~100 ms idle wait per key (the
    `fap_console` fixture's `run` has this already)."""
    from .tui.textual_compat import short_idle_waits

    with short_idle_waits():
        yield


@pytest.fixture
def fap_console(
    fap_board: Board, fap_config: ConsoleConfig, fap_emulator_options: str, tmp_path: Path
) -> PilotConsole:
    """The console on `fap_board`, steady for tests (no animation, blink or repaint
    throttle), capturing every byte to `tmp_path / "capture.jsonl"` (kept by pytest
    for a failed test: `fap-console decode` it)."""
    from .testing import open_console

    return open_console(
        fap_board, fap_emulator_options, fap_config, record=str(tmp_path / "capture.jsonl")
    )
