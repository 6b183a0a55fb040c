"""The `=` box takes exactly the numbers the command line takes (one parser), plus angles."""

from __future__ import annotations

import argparse
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st
from textual.pilot import Pilot
from tui_support import armed, cursor_now, drive, fast_app, open_dialog, sent_writes

from fap_console.commands.args import servo_value
from fap_console.protocol import ServoRange
from fap_console.tui.screens.value_entry import ValueEntry, parse_value

RANGE = ServoRange(20.0, 80.0)

# Forms int() and float() take that the command line refuses.
HOSTILE = ["1_0", "+10", "٤٥", "0x_ff", "0b11", "0o7", "1e2", "１２", "٤٥°", "+45°", "4_5°"]


@pytest.mark.parametrize("text", HOSTILE)
def test_what_the_command_line_refuses_the_box_refuses(text: str) -> None:
    if "°" not in text:
        with pytest.raises(argparse.ArgumentTypeError):
            servo_value(text)
    with pytest.raises(ValueError):
        parse_value(text, RANGE)


@given(st.text(alphabet=st.sampled_from("0123456789xXaAfF_+-. ٤１"), max_size=6))
def test_any_text_not_an_angle_means_the_same_value_in_the_box_and_on_the_command_line(
    text: str,
) -> None:
    try:
        cli: int | None = servo_value(text)
    except argparse.ArgumentTypeError:
        cli = None
    try:
        box: int | None = parse_value(text, RANGE)
    except ValueError:
        box = None
    assert box == cli


def test_typing_a_hostile_number_in_the_box_sends_nothing_and_says_why() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)
        before = cursor_now(app)
        for text in ("1_0", "+10", "٤٥", "0x_ff"):
            await open_dialog(pilot, ValueEntry, "equals_sign")
            await pilot.press(*text, "enter")
            assert isinstance(app.screen, ValueEntry), text
            error = str(app.screen.query_one("#entry-error").content)
            assert error == (
                f"value must be 0-255 (decimal), 0x00-0xFF (hex) or an angle like 45°, got {text!r}"
            )
            await pilot.press("escape")
        # Only the armed failsafe value goes out (the client's re-sends of it), no other.
        failsafe = app.config.failsafe[0]
        assert {frame.value for frame in sent_writes(app, before)} <= {failsafe}
        assert app.client.snapshot().servos[0].commanded == failsafe

    drive(app, scenario)
