"""A config file (through the CLI's loader) shapes the console; a bad one never reaches it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from textual.pilot import Pilot
from tui_support import armed, board_of, drive, fast_app, shown

from fap_console.cli import main
from fap_console.config import ConfigError, load_config
from fap_console.tui.screens.confirm import ArmConfirm
from fap_console.tui.widgets.slider import ServoSlider

CONFIG = """
poll_hz = 5.0
[servo.1]
name = "left-ail"
low = 0.0
high = 180.0
failsafe = 100
[servo.3]
name = "motor"
failsafe = 7
"""


def test_names_ranges_and_failsafe_values_come_from_the_file(tmp_path: Path) -> None:
    path = tmp_path / "console.toml"
    path.write_text(CONFIG)
    app = fast_app(config=load_config(path))

    async def scenario(pilot: Pilot[Any]) -> None:
        first = app.query_one("#servo-1", ServoSlider)
        assert "left-ail" in first.render().plain
        assert "motor" in app.query_one("#servo-3", ServoSlider).render().plain
        await pilot.press("a")
        assert isinstance(app.screen, ArmConfirm)
        question = shown(app.screen.query_one("Static"))
        assert "left-ail 100" in question and "motor 7" in question
        await pilot.press("n")
        await armed(pilot)
        board = board_of(app)
        assert tuple(board.commanded) == (100, 128, 7, 128)
        assert " 100  70.6°" in first.render().plain  # 100 of 255 over 0-180 degrees
        assert "poll 5 Hz" in app.query_one("#status").render().plain

    drive(app, scenario)


def test_a_bad_file_is_one_line_and_the_console_never_starts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text("[servo.2]\nfailsafe = 300\n")
    with pytest.raises(ConfigError) as caught:
        load_config(path)
    assert "line 2" in str(caught.value) and "servo.2.failsafe" in str(caught.value)
    assert main(["--config", str(path)]) == 1  # returns: no screen was started
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err and "Traceback" not in err
