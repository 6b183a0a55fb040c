"""ValueEntry: type an exact servo value (`=`): 0-255, hex like 0x3A, or an angle like 45°."""

from __future__ import annotations

from textual.app import ComposeResult
from textual.containers import Vertical
from textual.widgets import Static

from ... import typed_numbers
from ...protocol import ServoRange
from .dialog import DialogInput, FieldDialog

ANGLE_FORM = "an angle like 45°"


def parse_value(text: str, servo_range: ServoRange) -> int:
    """The servo value `text` means; ValueError with a one-line reason if it means none.

    Accepts what the command line accepts (`typed_numbers.servo_value`: `0`-`255`,
    `0x00`-`0xFF`), or an angle inside the permitted range written `45°`, `45deg` or
    `45d`, its number written by the same rule.
    """
    if not text.strip():
        raise ValueError(f"type a value 0-255, a hex value like 0x3A, or {ANGLE_FORM}")
    degrees = typed_numbers.angle(text)
    if degrees is None:
        return typed_numbers.servo_value(text, or_also=ANGLE_FORM)
    low, high = servo_range.low, servo_range.high
    if not servo_range.smallest <= degrees <= servo_range.largest:
        raise ValueError(f"{degrees:g}° is outside the permitted {low:g}°-{high:g}°")
    return servo_range.value(degrees)


class ValueEntry(FieldDialog[int | None]):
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

    def answer(self, text: str) -> int | None:
        return parse_value(text, self._range)

    def refused(self, reason: str) -> None:
        self.query_one("#entry-error", Static).update(reason)
