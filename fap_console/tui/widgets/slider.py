"""ServoSlider: one servo's 0-255 slider showing command, echo and read-back on one track.

Textual has no slider (the third-party one is GPL-3.0 and one-step only), so this
one is modelled on textual's `Switch`: documented BINDINGS, a reactive `value`,
a nested `Changed` message, `-state` CSS classes and DEFAULT_CSS for its look.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import ClassVar

from rich.style import Style
from rich.text import Text
from textual import events
from textual.binding import Binding, BindingType
from textual.geometry import Region, Size
from textual.message import Message
from textual.reactive import reactive
from textual.widget import Widget

from ...protocol import ServoRange
from ..format import angle_text, value_text

VALUE_MIN = 0
VALUE_MAX = 255
VALUE_CENTRE = 128
BIG_STEP = 16

COMMAND_GLYPH = "●"
ACK_GLYPH = "◆"
READBACK_GLYPH = "▲"
STALE_READBACK_GLYPH = "△"
"""The read-back mark while the read-back is old (the board stopped answering)."""
LEGEND = f"{COMMAND_GLYPH} commanded {ACK_GLYPH} echoed {READBACK_GLYPH} read-back"
"""What the three marks on a track mean (in the servo pane's title, and in help)."""
MARKS = (
    f"{COMMAND_GLYPH} {ACK_GLYPH} {READBACK_GLYPH} {STALE_READBACK_GLYPH}",
    "commanded, echo, read-back, old read-back",
)
"""The marks and what they show, as one row of the help screen."""

_NAME_WIDTH = 9
_PREFIX = 3 + _NAME_WIDTH + 1  # "▶1 " + name + gap
_SUFFIX = 1 + 3 + 7 + 7  # gap + value + angle + " LOCKED"
_MIN_TRACK = 5


class ServoSlider(Widget, can_focus=True):
    """A servo output as a slider: the commanded value, its echo and the board's read-back.

    Keys move the commanded value (see [BINDINGS][ServoSlider.BINDINGS]); so do a
    click or a drag on the track. Every move the user makes posts
    [ServoSlider.Changed][]; a move while locked posts [ServoSlider.Refused][] and
    changes nothing. Setting the reactives from code (the app mirroring the
    client's state) posts nothing.
    """

    # Priority, as the servo pane's selection keys are: every servo key is resolved in the
    # app's loop in the order typed (`down pageup 4 end`: pageup moves servo 2, not 4).
    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("left", "nudge(-1)", "-1", show=False, priority=True),
        Binding("right", "nudge(1)", "+1", show=False, priority=True),
        Binding("shift+left,pagedown", "nudge(-16)", "-16", show=False, priority=True),
        Binding("shift+right,pageup", "nudge(16)", "+16", show=False, priority=True),
        Binding("home", "jump(0)", "Min", show=False, priority=True),
        Binding("end", "jump(255)", "Max", show=False, priority=True),
        Binding("c", "jump(128)", "Centre", show=False, priority=True),
    ]
    """
    | Key(s) | Description |
    | :- | :- |
    | left / right | Commanded value -1 / +1. |
    | shift+left, pgdn / shift+right, pgup | Commanded value -16 / +16. |
    | home / end | Minimum (0) / maximum (255). |
    | c | Centre (128). |
    """

    COMPONENT_CLASSES: ClassVar[set[str]] = {
        "slider--name",
        "slider--track",
        "slider--command",
        "slider--ack",
        "slider--readback",
        "slider--value",
        "slider--locked",
    }
    """
    | Class | Description |
    | :- | :- |
    | `slider--name` | The servo's number and name. |
    | `slider--track` | The empty track. |
    | `slider--command` | The commanded value's mark (●). |
    | `slider--ack` | The echoed value's mark (◆). |
    | `slider--readback` | The board's read-back mark (▲). |
    | `slider--value` | The value and angle text. |
    | `slider--locked` | The LOCKED word while disarmed. |
    """

    ALLOW_SELECT = False

    DEFAULT_CSS = """
    ServoSlider {
        height: 1;
        width: 1fr;
        pointer: pointer;
        & > .slider--name { text-style: bold; }
        & > .slider--track { color: $foreground-muted; }
        & > .slider--command { color: $text; text-style: bold; }
        & > .slider--ack { color: $success; text-style: bold; }
        & > .slider--readback { color: $warning; text-style: bold; }
        & > .slider--value { color: $foreground; }
        & > .slider--locked { color: $error; text-style: bold; }
        &:focus { background: $boost; }
        &.-locked > .slider--track { color: $foreground-disabled; }
        &:ansi {
            & > .slider--track { color: ansi_bright_black; }
            & > .slider--command { color: ansi_bright_white; }
            & > .slider--ack { color: ansi_green; }
            & > .slider--readback { color: ansi_yellow; }
            & > .slider--locked { color: ansi_red; }
            &:focus { background: ansi_blue; }
        }
    }
    """

    value: reactive[int | None] = reactive(None)
    """The commanded value 0-255 (None until the client has commanded one)."""

    acknowledged: reactive[int | None] = reactive(None, repaint=False)
    """The value the board last echoed, drawn as ◆ on the same track."""

    readback: reactive[int | None] = reactive(None, repaint=False)
    """The value the board last reported on a read, drawn as ▲.

    A moving stick changes it at the poll rate: only the two cells its mark
    leaves and enters are repainted, not the whole line."""

    readback_stale: reactive[bool] = reactive(False, repaint=False)
    """True while the read-back is from before the link was lost: drawn as △."""

    locked: reactive[bool] = reactive(True)
    """While True (disarmed) every move is refused and the slider says LOCKED."""

    lock_hint: reactive[str] = reactive("")
    """While locked though armed (a motor before its own yes): what unlocks it, written
    on the track (`LOCKED: u unlocks the throttle`)."""

    class Changed(Message):
        """Posted when the user moves the slider (keys, mouse or an exact entry).

        Attributes:
            slider: The slider that moved.
            value: The new commanded value, 0-255.
        """

        def __init__(self, slider: ServoSlider, value: int) -> None:
            super().__init__()
            self.slider: ServoSlider = slider
            self.value: int = value

        @property
        def control(self) -> ServoSlider:
            """Alias for self.slider."""
            return self.slider

    class Refused(Message):
        """Posted when the user tries to move a locked slider; nothing was changed.

        Attributes:
            slider: The locked slider.
            value: The value the user asked for.
        """

        def __init__(self, slider: ServoSlider, value: int) -> None:
            super().__init__()
            self.slider: ServoSlider = slider
            self.value: int = value

        @property
        def control(self) -> ServoSlider:
            """Alias for self.slider."""
            return self.slider

    def __init__(
        self,
        number: int,
        servo_name: str,
        servo_range: ServoRange | None = None,
        *,
        name: str | None = None,
        id: str | None = None,
        classes: str | None = None,
        disabled: bool = False,
    ) -> None:
        """Initialise the slider.

        Args:
            number: The servo's number, 1-4 (shown, and used by the app to address it).
            servo_name: What the user calls it, e.g. "rudder".
            servo_range: Permitted angle, for the degrees shown beside the value.
        """
        super().__init__(name=name, id=id, classes=classes, disabled=disabled)
        self.number = number
        self.servo_name = servo_name
        self.servo_range = servo_range or ServoRange()
        self._dragging = False
        self._in_flight = 0
        self._hint: tuple[int, int, str] | None = None
        self._styles: dict[str, Style] = {}
        """Component styles, kept until the styles change (`notify_style_update`)."""
        """Where the lock's hint was last drawn: (track cells, first cell, text)."""
        self.mover: Callable[[ServoSlider.Changed], None] | None = None
        """Set by a host that acts on a move at once (the console): `request` hands it
        the Changed message in the key's own handler instead of posting it. A posted
        Changed climbs four message pumps to the app, and the screen update its own
        value change asked for ran first: 4-6 ms of a key's way to the wire (issue 19)."""

    # -- user intents -------------------------------------------------------------
    def request(self, value: int) -> bool:
        """Move to `value` on the user's behalf; False (and Refused posted) if locked."""
        value = max(VALUE_MIN, min(VALUE_MAX, int(value)))
        if self.locked:
            self.post_message(self.Refused(self, value))
            return False
        self.value = value
        self._in_flight += 1
        moved = self.Changed(self, value)
        if self.mover is not None:
            self.mover(moved)
        else:
            self.post_message(moved)
        return True

    @property
    def moving(self) -> bool:
        """True while a move is on its way to the host in a Changed message: the value
        shown is the user's newest, so a host mirroring its client must not put the
        client's older one back (the next key would start from it and a key would be
        lost). The host calls `delivered()` as it takes each Changed."""
        return self._in_flight > 0

    def delivered(self) -> None:
        """The host took one Changed message (see `moving`)."""
        self._in_flight = max(0, self._in_flight - 1)

    def _base(self) -> int:
        for candidate in (self.value, self.acknowledged, self.readback):
            if candidate is not None:
                return candidate
        return VALUE_CENTRE

    def action_nudge(self, delta: int) -> None:
        """Move the commanded value by `delta` (clamped to 0-255)."""
        self.request(self._base() + delta)

    def action_jump(self, value: int) -> None:
        """Move the commanded value straight to `value`."""
        self.request(value)

    # -- state -> look ------------------------------------------------------------
    def watch_locked(self, locked: bool) -> None:
        self.set_class(locked, "-locked")

    @property
    def pending(self) -> bool:
        """The commanded value is not (yet) what the board echoed: drawn in italics."""
        return self.value is not None and self.value != self.acknowledged

    def watch_acknowledged(self, old: int | None, new: int | None) -> None:
        self._refresh_marks(old, new)
        # The number's italics follow the echo. Drawn in `render`, not by a CSS class:
        # a class change restyles the widget, twice per key (sent, then echoed).
        if self.size.width:
            self.refresh(Region(self.size.width - _SUFFIX, 0, _SUFFIX, 1))

    def watch_readback(self, old: int | None, new: int | None) -> None:
        self._refresh_marks(old, new)

    def watch_readback_stale(self) -> None:
        self._refresh_marks(self.readback)

    def _refresh_marks(self, *values: int | None) -> None:
        """Repaint just the track cells a mark left and entered, and the cells the lock's
        hint left and took when it must move out of the marks' way (`_hint_place`)."""
        if not self.size.width:
            self.refresh()
            return
        cells = self._track_width()
        regions = [Region(_PREFIX + self._cell(v, cells), 0, 1, 1) for v in values if v is not None]
        if self.locked and self.lock_hint:
            _, kinds = self._marks(cells)
            place = self._hint_place(kinds)
            drawn = self._hint
            if drawn is None or drawn[0] != cells:
                self.refresh()  # not drawn yet at this width (or no words fitted)
                return
            if place != drawn[1:]:
                regions.append(Region(_PREFIX + drawn[1], 0, len(drawn[2]) + 2, 1))
                if place is not None:
                    regions.append(Region(_PREFIX + place[0], 0, len(place[1]) + 2, 1))
        if regions:
            self.refresh(*regions)

    def on_focus(self) -> None:
        self.refresh()

    def on_blur(self) -> None:
        self.refresh()

    def get_content_height(self, container: Size, viewport: Size, width: int) -> int:
        return 1

    def _track_width(self) -> int:
        return max(_MIN_TRACK, self.size.width - _PREFIX - _SUFFIX)

    @staticmethod
    def _cell(value: int, cells: int) -> int:
        return round(value * (cells - 1) / VALUE_MAX)

    def notify_style_update(self) -> None:
        self._styles.clear()
        super().notify_style_update()

    def _style(self, name: str) -> Style:
        """A component's style. Textual's own cache is cleared by every `refresh()`, so a
        moving stick (a refresh each poll) computed every style again for each render:
        its ancestors' backgrounds, a third of a repaint's time. The styles change only
        with the CSS, the classes or focus here (this app sets no inline styles on the
        slider's ancestors), and each of those calls `notify_style_update`."""
        style = self._styles.get(name)
        if style is None:
            style = self._styles[name] = self.get_component_rich_style(name)
        return style

    def render(self) -> Text:
        style = self._style
        cells = self._track_width()
        marker = "▶" if self.has_focus else " "
        text = Text(no_wrap=True, overflow="crop", end="")
        text.append(marker)
        text.append(f"{self.number} {self.servo_name[:_NAME_WIDTH]:<{_NAME_WIDTH}}")
        text.stylize(style("slider--name"), 1, 3 + _NAME_WIDTH)
        text.append(" ")
        track, kinds = self._marks(cells)
        if self.locked and self.lock_hint:
            self._write_hint(track, kinds)
        else:
            self._hint = None
        track_style = style("slider--track")
        start = 0
        while start < cells:
            end = start
            while end < cells and kinds[end] == kinds[start]:
                end += 1
            run_kind = kinds[start]
            text.append("".join(track[start:end]), style(run_kind) if run_kind else track_style)
            start = end
        shown = f" {value_text(self.value)}{angle_text(self.value, self.servo_range)}"
        # The gap and the number's padding go in a run of their own: an SVG export
        # draws a run that starts with a space without it (the number would touch the track).
        number = shown.lstrip(" ")
        text.append(shown[: len(shown) - len(number)])
        value_style = style("slider--value")
        text.append(number, value_style + Style(italic=True) if self.pending else value_style)
        text.append(" ")
        text.append("LOCKED" if self.locked else "      ", style("slider--locked"))
        return text

    def _marks(self, cells: int) -> tuple[list[str], list[str | None]]:
        """The bare track with its marks: each cell's glyph, and its mark's kind (None:
        track)."""
        track = ["┄" if self.locked else "─"] * cells
        kinds: list[str | None] = [None] * cells
        # Later marks win a shared cell: the command sits on top of its echo.
        for value, glyph, kind in (
            (
                self.readback,
                STALE_READBACK_GLYPH if self.readback_stale else READBACK_GLYPH,
                "slider--readback",
            ),
            (self.acknowledged, ACK_GLYPH, "slider--ack"),
            (self.value, COMMAND_GLYPH, "slider--command"),
        ):
            if value is not None:
                cell = self._cell(value, cells)
                track[cell] = glyph
                kinds[cell] = kind
        return track, kinds

    def _hint_place(self, kinds: list[str | None]) -> tuple[int, str] | None:
        """Where the lock's hint goes (its padded run's first cell) and which words.

        The longest words that fit the widest stretch free of marks (a moving read-back
        never covers them); shorter, or none, if none fits. But where and as it was drawn
        last while it still fits there with a free cell each side, and says what unlocks
        it or nothing longer fits: a moving stick then repaints its mark's two cells, not
        the line (issue 19: terminal bytes)."""
        cells = len(kinds)
        words = (f"LOCKED: {self.lock_hint}", self.lock_hint, "LOCKED")
        marks = [i for i, kind in enumerate(kinds) if kind is not None]
        edges = [-2, *marks, cells + 1]
        gaps = [(b - a - 3, a + 2) for a, b in zip(edges, edges[1:], strict=False)]
        room, start = max(gaps)
        best = next(((start, text) for text in words if len(text) + 2 <= room), None)
        drawn = self._hint
        if best is None or drawn is None or drawn[0] != cells or drawn[2] not in words:
            return best
        at, text = drawn[1], drawn[2]
        end = at + len(text) + 2
        fits = at >= 0 and end <= cells and not any(kinds[max(0, at - 1) : end + 1])
        if fits and (text != words[-1] or best[1] == text):
            return at, text
        return best

    def _write_hint(self, track: list[str], kinds: list[str | None]) -> None:
        """The lock's hint on the track (`_hint_place`), remembered for `_refresh_marks`."""
        place = self._hint_place(kinds)
        if place is None:
            self._hint = None
            return
        at, text = place
        track[at : at + len(text) + 2] = f" {text} "
        # One run for the words and the spaces between them: a space in the track's style
        # cost two style changes on the terminal per gap, each time the hint moved.
        kinds[at + 1 : at + len(text) + 1] = ["slider--locked"] * len(text)
        self._hint = (len(track), at, text)

    # -- mouse ----------------------------------------------------------------------
    def _value_at(self, x: int) -> int | None:
        cells = self._track_width()
        offset = x - _PREFIX
        if not 0 <= offset < cells:
            return None
        return round(offset * VALUE_MAX / (cells - 1))

    def on_mouse_down(self, event: events.MouseDown) -> None:
        self.focus()
        value = self._value_at(event.x)
        if value is not None and self.request(value):
            self._dragging = True
            self.capture_mouse()

    def on_mouse_move(self, event: events.MouseMove) -> None:
        if not self._dragging:
            return
        cells = self._track_width()
        offset = max(0, min(cells - 1, event.x - _PREFIX))
        value = round(offset * VALUE_MAX / (cells - 1))
        if value != self.value:
            self.request(value)

    def on_mouse_up(self, event: events.MouseUp) -> None:
        if self._dragging:
            self._dragging = False
            self.release_mouse()
