"""Small things a new user tripped on: the status line keeps the capture's file name, and the
command palette says that space is STOP there too."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st
from textual.command import CommandInput, CommandPalette
from textual.pilot import Pilot
from tui_support import armed, drive, fast_app, open_dialog, until

from fap_console.state import ArmState
from fap_console.tui.widgets.status import DATE_CELLS, StatusLine, elide_middle

NAME = "20261221-043238-046037-fapemu-console-1-30295.jsonl"
"""A capture file name as the console makes them: date, time, port, process."""


def status_text(app: Any) -> str:
    line = app.query_one(StatusLine)
    return line.render_line(0).text


@pytest.mark.parametrize("width", [120, 100])
def test_the_status_line_keeps_the_captures_file_name_whole_where_it_can(
    tmp_path: Path, width: int
) -> None:
    app = fast_app(record=str(tmp_path / "deep" / "folder" / NAME))

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: NAME in status_text(app), f"the file name at {width}")
        assert f"capture {NAME}" in status_text(app)  # its folder gave way, not its name

    drive(app, scenario, size=(width, 24))


@pytest.mark.parametrize(
    ("width", "stamp", "end"), [(80, "20261221-043238", ".jsonl"), (60, "20261221", "l")]
)
def test_the_name_keeps_its_date_and_its_end(
    tmp_path: Path, width: int, stamp: str, end: str
) -> None:
    """At 60 columns the even split kept 7 of the date's 8 digits (`2026122…5.jsonl`).
    There the round trip's width (6.8 or 13.9 ms on a loaded machine) moves the room a
    cell: the end kept is the name's last cell or more."""
    app = fast_app(record=str(tmp_path / NAME))

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: "capture 2026" in status_text(app), "the capture's name")
        text = status_text(app)
        shown = text.split("capture ", 1)[1].rstrip()
        head, _, tail = shown.partition("…")
        assert NAME.startswith(head) and NAME.endswith(tail)
        assert head.startswith(stamp) and tail.endswith(end), text

    drive(app, scenario, size=(width, 24))


@given(name=st.text(st.characters(codec="ascii"), min_size=1, max_size=80), room=st.integers(0, 90))
def test_an_elided_name_fits_and_keeps_its_date_and_its_last_cell(name: str, room: int) -> None:
    dated = "20261221-" + name
    shown = elide_middle(dated, room)
    assert len(shown) == min(len(dated), room if room >= 2 else 0)
    if len(dated) <= room:
        assert shown == dated
    elif room >= DATE_CELLS + 2:
        head, _, tail = shown.partition("…")
        assert head.startswith("20261221") and dated.startswith(head)
        assert tail and dated.endswith(tail)


def test_the_palette_says_space_is_stop_and_space_stops() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        await open_dialog(pilot, CommandPalette, "ctrl+p")
        prompt = app.screen.query_one(CommandInput).placeholder
        assert "space is STOP" in prompt
        await pilot.press("space")
        await until(pilot, lambda: app.client.snapshot().arm is ArmState.DISARMED, "STOP")
        assert not isinstance(app.screen, CommandPalette)

    drive(app, scenario)
