"""ValueEntry: type an exact servo value (`=`): 0-255, hex like 0x3A, or an angle like 45°."""

from __future__ import annotations

import re

from textual.app import ComposeResult
from textual.containers import Vertical
from textual.widgets import Input, Static

from ...protocol import ServoRange
from .dialog import DialogInput, InputDialog

_ANGLE = re.compile(r"^\s*([-+]?\d+(?:\.\d+)?)\s*(?:°|deg|d)\s*$", re.IGNORECASE)


def parse_value(text: str, servo_range: ServoRange) -> int:
    """The servo value `text` means; ValueError with a one-line reason if it means none.

    Accepts a decimal value `0`-`255`, a hex value `0x00`-`0xFF`, or an angle
    inside the permitted range written `45°`, `45deg` or `45d`.
    """
    stripped = text.strip()
    if not stripped:
        raise ValueError("type a value 0-255, a hex value like 0x3A, or an angle like 45°")
    angle = _ANGLE.match(stripped)
    if angle:
        degrees = float(angle.group(1))
        low, high = servo_range.low, servo_range.high
        if not servo_range.smallest <= degrees <= servo_range.largest:
            raise ValueError(f"{degrees:g}° is outside the permitted {low:g}°-{high:g}°")
        return servo_range.value(degrees)
    try:
        value = int(stripped, 16) if stripped.lower().startswith("0x") else int(stripped, 10)
    except ValueError:
        raise ValueError(
            f"{stripped!r} is not a value: type 0-255, a hex value like 0x3A, or an angle like 45°"
        ) from None
    if not 0 <= value <= 255:
        raise ValueError(f"{value} is out of range: servo values are 0-255")
    return value


class ValueEntry(InputDialog[int | None]):
    """Dismisses with the value typed (enter) or None (escape)."""

    def __init__(self, number: int, servo_name: str, servo_range: ServoRange, current: int | None):
        super().__init__()
        self._number = number
        self._servo_name = servo_name
        self._range = servo_range
        self._current = current

    def compose_dialog(self) -> ComposeResult:
        with Vertical(id="entry-box") as box:
            box.border_title = f"Servo {self._number} {self._servo_name}: exact value"
            yield Static(
                f"0-255, 0x00-0xFF, or an angle {self._range.low:g}°-{self._range.high:g}° "
                "(e.g. 45°). Enter sets, escape cancels.",
                markup=False,
            )
            now = "" if self._current is None else f" (now {self._current})"
            yield DialogInput(placeholder=f"value{now}", id="entry-input")
            yield Static("", id="entry-error", markup=False)

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        try:
            value = parse_value(event.value, self._range)
        except ValueError as error:
            self.query_one("#entry-error", Static).update(str(error))
            return
        self.dismiss(value)
