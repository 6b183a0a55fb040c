"""ReadbackPane: what the board reports for each servo, with a sparkline of recent history."""

from __future__ import annotations

from collections import deque
from typing import ClassVar

from rich.text import Text
from textual.app import ComposeResult
from textual.containers import Horizontal, Vertical
from textual.geometry import Region
from textual.reactive import reactive
from textual.widget import Widget

from ...state import Control, ServoView, Snapshot
from ..format import angle_text, value_text
from .mode import control_word
from .textline import TextLine, changed_spans

HISTORY = 120
"""Samples kept per servo (at the sampling rate the app chooses, 1 Hz by default)."""

_BARS = "▁▂▃▄▅▆▇█"


class Sparkline(Widget):
    """Recent read-backs on a fixed 0-255 scale, newest on the right, one cell per sample.

    Not textual's Sparkline: that one rescales to the data's min and max (a one-count
    jitter would fill the cell) and blends a colour per bar, which costs bytes on a
    slow SSH link. Here a constant stick draws a flat line and repaints nothing.
    """

    DEFAULT_CSS = """
    Sparkline { height: 1; width: 1fr; color: $warning; }
    Sparkline:ansi { color: ansi_yellow; }
    """

    samples: reactive[tuple[int, ...]] = reactive((), repaint=False)
    """The values drawn, oldest first."""

    def _bars(self, samples: tuple[int, ...]) -> str:
        width = self.size.width
        shown = samples[-width:] if width else ()
        return "".join(_BARS[round(v * 7 / 255)] for v in shown).rjust(width)

    def push(self, samples: tuple[int, ...]) -> None:
        """Take a new history; cells that do not change are not repainted."""
        self.samples = samples

    def watch_samples(self, old: tuple[int, ...], new: tuple[int, ...]) -> None:
        # Each sample shifts every bar left, but a bar beside its equal (a stick held,
        # a slow one) is the same cell after the shift: runs of changed cells, not one
        # span from the first to the last. Two unchanged bars (6 bytes) cost more than the
        # cursor move over them (3-5), so only gaps of one are repainted with the rest.
        spans = changed_spans(self._bars(old), self._bars(new), gap=2)
        if spans:
            self.refresh(*(Region(start, 0, end - start, 1) for start, end in spans))

    def render(self) -> Text:
        return Text(self._bars(self.samples), no_wrap=True, end="")


class ReadbackRow(Horizontal):
    """One servo: name, read-back value and angle, and its sparkline."""

    DEFAULT_CSS = """
    ReadbackRow { height: 1; }
    ReadbackRow > TextLine { width: 24; }
    """

    def __init__(self, number: int, servo: ServoView) -> None:
        super().__init__(id=f"readback-{number}")
        self.number = number
        self._servo = servo
        self._text: str | None = None
        self._history: deque[int] = deque(maxlen=HISTORY)
        self._value = TextLine()
        self._spark = Sparkline()
        self.show(servo)

    def compose(self) -> ComposeResult:
        yield self._value
        yield self._spark

    @property
    def parts(self) -> tuple[Widget, ...]:
        """What shows the values (the pane's look for old values is theirs)."""
        return self._value, self._spark

    def _label(self, servo: ServoView) -> str:
        return (
            f"{self.number} {servo.name[:9]:<9} "
            f"{value_text(servo.readback)}{angle_text(servo.readback, servo.range)}"
        )

    def show(self, servo: ServoView) -> None:
        self._servo = servo
        text = self._label(servo)
        if text != self._text:
            self._text = text
            self._value.text = text

    def sample(self) -> None:
        """Append the latest read-back to the history (called at the sparkline rate)."""
        if self._servo.readback is None:
            return
        self._history.append(self._servo.readback)
        self._spark.push(tuple(self._history))


class ReadbackPane(Vertical):
    """The board's read-backs; in SAFETY PILOT it says these are the safety pilot's inputs.

    Its look in each state (plain, safety pilot, old values) is a component class's in the
    app's CSS (`readback-pane--plain`, `--safety-pilot`, `--old`), worn as inline styles
    of the pane and its rows' text: a CSS class on the pane made textual restyle it and
    its 12 descendants at every change (4-10 ms on this machine, at a replay's seek
    between a lost link and a live one), inline styles only repaint them."""

    DEFAULT_CSS = """
    ReadbackPane { height: auto; }
    """

    COMPONENT_CLASSES: ClassVar[set[str]] = {
        "readback-pane--plain",
        "readback-pane--safety-pilot",
        "readback-pane--old",
    }

    TITLES: ClassVar[dict[Control, str]] = {
        Control.UNKNOWN: "Board read-back",
        Control.AUTOPILOT: "Board read-back: the autopilot's commands",
        Control.SAFETY_PILOT: "Board read-back: the SAFETY PILOT's inputs (sticks)",
    }
    STALE_TITLE = "Board read-back: OLD values, none read since the link was lost"

    def __init__(self, snapshot: Snapshot, *, id: str | None = None) -> None:
        super().__init__(id=id)
        self._title: str | None = None
        self._look = "plain"
        self._worn: str | None = None
        """The look the inline styles are of (None: none yet, the CSS's own)."""
        self._styled = False
        self._old_rows: tuple[bool, ...] = ()
        """Per row: its value is old while the others come in (`ServoView.readback_old`)."""
        self._rows = [ReadbackRow(n, servo) for n, servo in enumerate(snapshot.servos, start=1)]
        self.show(snapshot)
        self.show_readback(snapshot)

    def compose(self) -> ComposeResult:
        yield from self._rows

    def on_mount(self) -> None:
        self._styled = True  # its components have their styles (not yet `is_mounted`)
        self._wear()
        self.watch(self.app, "theme", self._rethemed, init=False)

    def _rethemed(self) -> None:
        # A new theme gives the components new colours: worn again once they have them.
        self.call_after_refresh(self._wear, True)

    @property
    def look(self) -> str:
        """`plain`, `safety-pilot` or `old` (values not read since the link was lost)."""
        return self._look

    def _wear(self, again: bool = False) -> None:
        if not self._styled or (self._worn == self._look and not again):
            return
        self._worn = self._look
        look = self.get_component_styles(f"readback-pane--{self._look}")
        styles = self.styles
        styles.border_top = look.border_top  # same edge, other type or colour: no layout
        styles.border_title_color = look.border_title_color
        styles.border_title_style = look.border_title_style
        old = self._look == "old"
        aged = self.get_component_styles("readback-pane--old")
        rows_old = self._old_rows or (False,) * len(self._rows)
        for row, row_old in zip(self._rows, rows_old, strict=True):
            worn = look if old else aged if row_old else None
            for part in row.parts:
                part.styles.color = worn.color if worn is not None else None
                part.styles.text_style = worn.text_style if worn is not None else None

    def show_readback(self, snapshot: Snapshot) -> None:
        """The latest read-backs (the app calls this at the read-back rate), and which of
        them are old while the others come in (news only as they come)."""
        for row, servo in zip(self._rows, snapshot.servos, strict=True):
            row.show(servo)
        self.show(snapshot)

    def show(self, snapshot: Snapshot) -> None:
        """Say whose values these are, or that they are old; changes with the state, at once."""
        # Old values, if there are any to call old (a port that never opened has none).
        stale = snapshot.readback_stale and any(s.readback is not None for s in snapshot.servos)
        # Whose values, as the control badge says it: not the last word seen once that is
        # old news (the badge said UNKNOWN, this title "the autopilot's commands").
        control = control_word(snapshot)
        title = self.STALE_TITLE if stale else self.TITLES[control]
        old_rows = () if stale else tuple(s.readback_old for s in snapshot.servos)
        if any(old_rows):
            numbers = ", ".join(str(n) for n, old in enumerate(old_rows, start=1) if old)
            title += "; " if ":" in title else ": "
            title += f"servo {numbers} OLD, not read while the others are"
        if title != self._title:
            self._title = title
            self.border_title = title
            sp = control is Control.SAFETY_PILOT
            self._look = "old" if stale else "safety-pilot" if sp else "plain"
            self._old_rows = old_rows
            self._wear(again=True)

    def sample(self) -> None:
        """Advance every sparkline by one sample."""
        for row in self._rows:
            row.sample()
