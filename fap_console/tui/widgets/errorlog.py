"""ErrorLog: timestamped errors and state changes, bounded, with counts by kind in its title."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass
from typing import ClassVar

from rich.cells import cell_len
from rich.segment import Segment
from rich.text import Text
from textual import events
from textual.geometry import Region, Size
from textual.strip import Strip
from textual.timer import Timer
from textual.widgets import RichLog

from ...events import ArmChanged, ClientEvent, ControlChanged, LinkChanged, Problem
from ...state import ErrorKind, Snapshot
from ..format import clock_time, shorten
from ..textual_compat import can_edit_lines, forget_rendered_lines
from .textline import TextLine, changed_spans

MAX_LINES = 500
"""Lines kept; older ones scroll away (the capture file keeps everything)."""

_ORDER = {kind: i for i, kind in enumerate(ErrorKind)}

FILL_SLICE = 10
"""Entries rendered at a time while idle into a refilled log's scrollback."""
FILL_EVERY = 0.05
"""Seconds between those slices (off the path of a key: a slice takes about 2 ms)."""
_TIME_CELLS = len(clock_time(0.0)) + 1
"""`12:00:00.123 `: the cells before an entry's body."""
_JOINERS = frozenset({"\u200d", "\ufe0f"})
"""Characters whose width depends on the one before them (rich's `cell_len`)."""
_PENDING = Strip([])
"""A scrollback line not rendered yet (`ErrorLog` renders it before it is shown)."""


SHORT_NAMES = {
    ErrorKind.GENERAL: "0xFF",
    ErrorKind.SAFETY_PILOT: "0xFE",
    ErrorKind.CHECKSUM: "0xFD",
    ErrorKind.UNKNOWN_CODE: "board error",
    ErrorKind.CORRUPT_REPLY: "bad reply",
    ErrorKind.ECHO_MISMATCH: "mismatch",
    ErrorKind.UNMATCHED: "unmatched",
    ErrorKind.GARBAGE: "garbage",
    ErrorKind.REFUSED: "refused",
    ErrorKind.CONSOLE: "console",
}
"""Shorter names for the title when the full ones do not fit (80 columns, traffic open)."""


def count_title(snapshot: Snapshot, width: int = 0) -> str:
    """`Log: timeout 2 · checksum (0xFD) 1`, the counts the client keeps, in a fixed order,
    then how many of the console's own mode probes the board refused (0xFE: the expected
    answer in SAFETY PILOT, so not an error) and how many error answers the check asked
    for (`expected in the check: 76`: its bad frames, its probes in MANUAL). Short names
    if the full ones would not fit in `width` cells (0: no limit), and neither of those
    if even the short ones do not: every error count stays visible."""
    counts = sorted(
        ((kind, n) for kind, n in snapshot.counters.errors.items() if n),
        key=lambda item: _ORDER.get(item[0], len(_ORDER)),
    )
    probes = snapshot.counters.probe_refusals
    expected = sum(snapshot.counters.expected.values())
    text = ""
    tries = (
        (None, "probes refused (0xFE)", "expected in the check"),
        (SHORT_NAMES, "probes 0xFE", "expected"),
        (SHORT_NAMES, "", ""),
    )
    for names, probe, asked in tries:
        parts = [f"{names.get(k, k.value) if names else k.value} {n}" for k, n in counts]
        text = "Log: " + (" · ".join(parts) if parts else "no errors")
        if probes and probe:  # the last resort leaves out what is not an error
            text += f" │ {probe} {probes}"
        if expected and asked:
            text += f" │ {asked}: {expected}"
        if not width or len(text) + 2 <= width:
            break
    return text


_SELF_EXPLAINED = frozenset({ErrorKind.GARBAGE})
"""Kinds whose messages say what they are ("skipped 2 bytes: 3c 99") without the kind's name."""
_CODES = {
    ErrorKind.GENERAL: "(0xFF)",
    ErrorKind.SAFETY_PILOT: "(0xFE)",
    ErrorKind.CHECKSUM: "(0xFD)",
}
"""A message naming the board's error code names its kind already."""


def event_entry(event: ClientEvent) -> tuple[float, str, str] | None:
    """(time, text, kind) of the log entry for a client event; None if the log skips it."""
    match event:
        case Problem(t=t, kind=kind, message=message, expected=expected):
            code = _CODES.get(kind)
            if kind.value in message or kind in _SELF_EXPLAINED or (code and code in message):
                body = message
            else:
                body = f"{kind.value}: {message}"
            if expected:  # the answer the check asked for: said, not an error
                return t, f"{body} (expected)", "log-note"
            return t, body, "log-error"
        case ControlChanged(t=t, old=old, new=new):
            return t, f"control {old.value} → {new.value}", "log-control"
        case LinkChanged(t=t, state=state, detail=detail):
            return t, f"link {state.value}" + (f": {detail}" if detail else ""), "log-link"
        case ArmChanged(t=t, state=state, reason=reason):
            return t, state.value + (f" ({reason})" if reason else ""), "log-arm"
    return None


_STYLES = {
    "log-error": "bold red",
    "log-control": "bold yellow",
    "log-link": "cyan",
    "log-arm": "bold magenta",
    "log-note": "",
}


def entry_text(t: float, body: str, kind: str, repeats: int = 1, *, plain: bool = False) -> Text:
    """`12:00:00.123 body`, and ` (×N)` when the same entry came N times in a row.

    Each gap ends the run before it: an SVG export (a screenshot) draws a run that
    starts with a space without it, gluing the time to the text. `plain` (NO_COLOR):
    the time is not dimmed, so every line is the terminal's own foreground (the kinds
    that matter keep their bold)."""
    text = Text(overflow="fold", end="")
    text.append(clock_time(t) + " ", "" if plain else "dim")
    text.append(body, _STYLES[kind])
    if repeats > 1:
        text.append(" ", _STYLES[kind])
        text.append(f"(×{repeats})", "bold")
    return text


class LogTitle(TextLine):
    """The log's title line with the counts: `─Log: timeout 2 · checksum (0xFD) 1───…`.

    A line of its own rather than the log's border title: changing a border title
    repaints the whole pane, and the counts change with every refused probe.
    """

    DEFAULT_CSS = """
    LogTitle { color: $foreground; }
    LogTitle > .log-title--rule { color: $primary; }
    """

    COMPONENT_CLASSES: ClassVar[set[str]] = {"log-title--rule"}

    _snapshot: Snapshot | None = None

    def show(self, snapshot: Snapshot) -> None:
        """The counts in `snapshot`, in the words that fit the line."""
        self._snapshot = snapshot
        self.text = count_title(snapshot, self.size.width)

    def on_resize(self) -> None:
        if self._snapshot is not None:
            self.show(self._snapshot)

    def line(self, text: str) -> str:
        return f"─{text}".ljust(self.size.width, "─")

    def render(self) -> Text:
        rule = self.get_component_rich_style("log-title--rule")
        line = Text(self.line(self.text), no_wrap=True, overflow="crop", end="")
        line.stylize(rule, 0, 1)
        line.stylize(rule, 1 + len(self.text))
        return line


@dataclass
class _Entry:
    t: float
    body: str
    kind: str
    repeats: int = 1

    def text(self, plain: bool = False) -> Text:
        return entry_text(self.t, self.body, self.kind, self.repeats, plain=plain)

    def after_time(self) -> str:
        """`text().plain` after the time and its space: the body, and the count."""
        return self.body if self.repeats <= 1 else f"{self.body} (×{self.repeats})"


class ErrorLog(RichLog):
    """The console's log pane. Long entries wrap at the pane's width, and wrap again
    when it changes; the view follows the newest entry (unless scrolled back), also
    when the pane shrinks. The same entry again and again (a probe refused every half
    second) stays one line with a count. Not focusable: keys always reach the sliders."""

    DEFAULT_CSS = """
    ErrorLog { height: 1fr; overflow-x: hidden; }
    """

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(max_lines=MAX_LINES, min_width=20, wrap=True, markup=False, id=id)
        self.can_focus = False
        self.title_line = LogTitle("Log: no errors")
        """Where the counts go; the app places it above the log."""
        self._entries: deque[_Entry] = deque(maxlen=MAX_LINES)
        """Every entry kept, so the lines can be wrapped again at a new width."""
        self._wrapped_at = 0
        """The width the lines are wrapped at; 0 until the pane has a size."""
        self._written_at = 0
        """The width `RichLog` wrote its lines at since its last `clear` (0: none yet)."""
        self._following = True
        """The view is at the newest entry and stays there (False once scrolled back)."""
        self._last_lines = 0
        self._last_problem = ""
        self.aliases: tuple[tuple[str, str], ...] = ()
        """Long names (the port URL) and what to call them instead."""
        self._unrendered: list[_Entry] = []
        """The oldest entries of a refill whose lines are not rendered yet, oldest first:
        their lines are the first `_unrendered_lines` of `lines` (placeholders), the
        newest entry's last."""
        self._unrendered_lines = 0
        self._filling: Timer | None = None

    @property
    def entry_texts(self) -> list[str]:
        """Every entry kept, as plain text on one line each (however it is wrapped)."""
        return [entry.text().plain for entry in self._entries]

    @property
    def unrendered(self) -> int:
        """Lines of the scrollback not rendered yet (after a refill: rendered when shown,
        or a few at a time while idle)."""
        return self._unrendered_lines

    @property
    def caught_up(self) -> bool:
        """The view is where it will come to rest: scrolled back by the person, or at the
        newest entry (a write's scroll to the end lands only after the next refresh), with
        the scrollbar's thumb where the view is."""
        if self._following and self.scroll_y < self.max_scroll_y:
            return False
        return not self.show_vertical_scrollbar or (
            self.vertical_scrollbar.position == self.scroll_y
        )

    def show(self, snapshot: Snapshot) -> None:
        """Update the counts in the title line if they changed."""
        self.title_line.show(snapshot)

    def add_events(self, events: Iterable[ClientEvent]) -> None:
        batch = list(events)
        # Into an empty log (a replay's seek refills it: a thousand entries at once), the
        # entries first and their lines once, only those kept, with one scroll to the end:
        # written one by one, each was rendered and scrolled to, dropped ones too (2.6 s of
        # an hour-long capture's seek to its end). Only what the pane shows is rendered
        # then (`_rewrap`).
        at_once = not self._entries and len(batch) > 1
        self._take(batch, write=not at_once)
        if at_once and self._entries and self._wrapped_at:
            self._rewrap()  # and at the newest line at once, if following

    def restart(self, events: Iterable[ClientEvent]) -> None:
        """The log again from `events` alone (a replay's seek): what `clear()` then
        `add_events(events)` leave, with the lines replaced in one go. Cleared first, the
        pane's height of lines went to nothing and back, and each change of it lays the
        whole screen out again; replaced, it changes (and asks for a layout) only if the
        new lines' does: a seek in a long capture keeps the log full."""
        if not self._wrapped_at or not can_edit_lines(self):
            self.clear()
            self.add_events(events)
            return
        self._entries.clear()
        self._last_lines = 0
        self._take(list(events), write=False)
        self._rewrap()

    def _take(self, batch: list[ClientEvent], *, write: bool) -> None:
        for event in batch:
            if isinstance(event, LinkChanged) and event.detail == self._last_problem:
                # The disconnect itself was just logged with this reason: say it once.
                event = LinkChanged(event.t, event.state)
            if isinstance(event, Problem):
                self._last_problem = event.message
            entry = event_entry(event)
            if entry is not None:
                self.add(*entry, write=write)

    def note(self, t: float, message: str) -> None:
        """A line from the console itself (e.g. a refused key), not from the client."""
        self.add(t, message, "log-note")

    def add(self, t: float, body: str, kind: str, *, write: bool = True) -> None:
        """Append an entry, or count it on the last line if it is the same again (`write`
        False: the entry only, its lines written later)."""
        body = shorten(body, self.aliases)
        last = self._entries[-1] if self._entries else None
        if last is not None and (last.body, last.kind) == (body, kind):
            last.t, last.repeats = t, last.repeats + 1
            if not write or not self._wrapped_at:
                return
            if self._rewrite_last(last.text(self.app.no_color)):
                return
            if not can_edit_lines(self):
                self._rewrap()
                return
            # It needs another number of lines now: drop it and write it again.
            del self.lines[-self._last_lines :]
            forget_rendered_lines(self)
            self._write(last)
            return
        entry = _Entry(t, body, kind)
        self._entries.append(entry)
        if write and self._wrapped_at:
            self._write(entry)

    def _write(self, entry: _Entry, scroll: bool | None = None) -> None:
        text = entry.text(self.app.no_color)
        follow = self._following if scroll is None else scroll
        before = len(self.lines)
        self.write(text, width=self._wrapped_at, scroll_end=False)
        if follow:
            self._follow()
        added = len(self.lines) - before
        if len(self.lines) >= MAX_LINES:
            # The oldest lines were dropped to make room: count what this entry takes.
            added = len(self._strips(text, self._wrapped_at))
            dropped = before + added - len(self.lines)
            if dropped > 0 and self._unrendered_lines:
                self._unrendered_lines = max(0, self._unrendered_lines - dropped)
                if not self._unrendered_lines:
                    self._unrendered.clear()
        self._last_lines = added

    def on_resize(self, event: events.Resize) -> None:
        self._fit_width()
        if self._following:
            # Shrinking keeps the top line in view; the newest one is what matters.
            self._follow()

    def _fit_width(self) -> None:
        """The lines wrapped again if the width they may take changed (a resize, or the
        scrollbar shown or hidden). Only the lines in view are rendered (`_rewrap`)."""
        width = self.scrollable_content_region.width
        if width and width != self._wrapped_at:
            self._wrapped_at = width
            self._rewrap()

    def _follow(self) -> None:
        # After the next refresh (the lines' new height is known then). Forced: until that
        # layout has given the pane its scrollbar, a plain scroll_end is refused as
        # overflow the style does not allow, and the newest lines stayed out of view.
        self.scroll_end(animate=False, immediate=False, x_axis=False, force=True)

    def _rewrap(self) -> None:
        """Every entry's lines again at the pane's width, the last MAX_LINES of them, as
        writing the entries one by one leaves them. Only the newest that fill the pane
        are rendered now: the lines above them are counted (an entry narrower than the
        pane is one line), so the height and the scrollbar are right at once, and each
        is rendered before it is shown (scrolled to) or, a few at a time, while idle.
        An hour-long capture's seek spent most of its time rendering 500 entries."""
        width = self._wrapped_at
        entries = list(self._entries)
        room = max(self.scrollable_content_region.height, 1)
        tail, lines = len(entries), 0
        while tail > 0 and lines < room:  # the newest entries, as many as fill the pane
            tail -= 1
            lines += self._height(entries[tail], width)[0]
        older, widest = 0, 0
        for entry in entries[:tail]:
            height, cells = self._height(entry, width)
            older += height
            widest = max(widest, cells)
        if can_edit_lines(self) and width == self._written_at:
            self._replace_lines(entries[:tail], older, widest, entries[tail:])
        else:
            # A new width (a resize lays the screen out anyway): through `clear` and
            # `write`, so that RichLog's own count of its widest line is this width's.
            self._written_at = width
            RichLog.clear(self)  # the lines, not the entries (ErrorLog.clear drops those)
            self._unrendered, self._unrendered_lines = [], 0
            for entry in entries[tail:]:
                self._write(entry, scroll=False)
            older = min(older, MAX_LINES - len(self.lines))
            if older > 0:
                self._unrendered, self._unrendered_lines = entries[:tail], older
                self.lines[:0] = [_PENDING] * older
                # The newest write's width, or wider: as if the older lines were written too.
                self.virtual_size = Size(max(self.virtual_size.width, widest), len(self.lines))
                self._fill_later()
        self.refresh()
        if self._following:
            # There at once: the next frame shows the newest lines, not the oldest (all
            # of which it would render first, then scroll away from).
            self.scroll_to(y=self.max_scroll_y, animate=False, immediate=True, force=True)

    def _replace_lines(
        self, pending: list[_Entry], older: int, widest: int, newest: list[_Entry]
    ) -> None:
        """`_rewrap`'s lines in place of the old ones: the `newest` entries rendered as
        `write` renders them, under `older` placeholder lines for the `pending` entries
        (`widest` cells at most). The virtual size is set once, at the end: written
        through `clear` and `write` it changed with every entry, and each change asks
        for a layout of the whole screen (a replay's seek: two a seek, 8-10 ms each)."""
        plain = self.app.no_color
        shown: list[Strip] = []
        drawn = 0
        """The widest newest line's cells before padding, as `write` counts it."""
        for entry in newest:
            rendered = self._lines_of(entry.text(plain), self._wrapped_at)
            strips = Strip.from_lines(rendered) or [Strip.blank(self._wrapped_at)]
            for strip in strips:
                strip.adjust_cell_length(self._wrapped_at)
            shown.extend(strips)
            cells = (sum(s.cell_length for s in line) for line in rendered)
            drawn = max(drawn, max(cells, default=self._wrapped_at))
            self._last_lines = len(strips)
        shown = shown[-MAX_LINES:]
        older = min(older, MAX_LINES - len(shown))
        if older > 0:
            self._unrendered, self._unrendered_lines = pending, older
            self.lines = [_PENDING] * older + shown
            drawn = max(drawn, widest)  # as if the older lines were written too
        else:
            self._unrendered, self._unrendered_lines = [], 0
            self.lines = shown
        forget_rendered_lines(self)
        self.virtual_size = Size(drawn, len(self.lines))  # the same as before: no layout
        if older > 0:
            self._fill_later()

    def _height(self, entry: _Entry, width: int) -> tuple[int, int]:
        """(lines, widest line's cells) of `entry` wrapped at `width`; rendered only if it
        does not fit on one line."""
        rest = entry.after_time()
        # The time is ASCII: the rest's cells (cached by rich for a body seen before)
        # count, unless it starts with what joins onto the character before it.
        if rest[:1] not in _JOINERS and "\n" not in rest and "\t" not in rest:
            cells = _TIME_CELLS + cell_len(rest)
            if cells <= width:
                return 1, cells
        lines = self._lines_of(entry.text(self.app.no_color), width)
        return len(lines), max((sum(s.cell_length for s in line) for line in lines), default=0)

    def render_line(self, y: int) -> Strip:
        line = self.scroll_offset.y + y
        if line < self._unrendered_lines:
            self._render_unrendered(line)
        return super().render_line(y)

    def _render_unrendered(self, down_to: int = 0, most: int = MAX_LINES) -> None:
        """Render the refill's unrendered lines from its newest entry back, until line
        `down_to` is rendered (0: all), or `most` entries were."""
        width, plain = self._wrapped_at, self.app.no_color
        end = self._unrendered_lines
        while self._unrendered and end > down_to and most > 0:
            most -= 1
            strips = self._strips(self._unrendered.pop().text(plain), width)
            start = end - len(strips)
            self.lines[max(start, 0) : end] = strips[max(-start, 0) :]
            end = max(start, 0)
        self._unrendered_lines = end if self._unrendered else 0
        if not self._unrendered_lines:
            self._unrendered.clear()

    def _fill_later(self) -> None:
        if self._filling is None:
            self._filling = self.set_interval(FILL_EVERY, self._fill_some)
        else:
            self._filling.reset()
            self._filling.resume()

    def _fill_some(self) -> None:
        """A slice of the scrollback rendered, while idle (a seek's refill renders only
        what the pane shows)."""
        if self._unrendered_lines:
            self._render_unrendered(most=FILL_SLICE)
        elif self._filling is not None:
            self._filling.pause()

    def watch_show_vertical_scrollbar(self, shown: bool) -> None:
        # textual 8.2.8 moves the scrollbar's thumb on a scroll only while the bar is shown:
        # a scroll to the end before the layout that shows it left the thumb at the top.
        if shown:
            self.vertical_scrollbar.position = self.scroll_y
        # The bar takes a column (or gives it back) without a resize of the pane: wrapped
        # at the old width, each full line's last character sat under the bar. Called in
        # the layout that shows the bar, so its first frame has the new lines.
        self._fit_width()

    def watch_scroll_y(self, old_value: float, new_value: float) -> None:
        super().watch_scroll_y(old_value, new_value)
        self._following = new_value >= self.max_scroll_y

    def _lines_of(self, text: Text, width: int) -> list[list[Segment]]:
        options = self.app.console.options.update_width(width)
        return list(Segment.split_lines(self.app.console.render(text, options)))

    def _strips(self, text: Text, width: int) -> list[Strip]:
        """`text`'s lines as `write` makes them at `width`."""
        strips = Strip.from_lines(self._lines_of(text, width))
        for strip in strips:
            strip.adjust_cell_length(width)
        return strips

    def _rewrite_last(self, text: Text) -> bool:
        """Put `text` in place of the last entry and repaint only its lines, if it fits."""
        width = self._wrapped_at
        strips = self._strips(text, width)
        n = self._last_lines
        if not n or len(strips) != n or len(self.lines) < n or not can_edit_lines(self):
            return False
        first = len(self.lines) - n
        old = self.lines[-n:]
        self.lines[-n:] = strips
        forget_rendered_lines(self)
        # Repaint only what changed (the time and the count), line by line.
        for i, (before, after) in enumerate(zip(old, strips, strict=True)):
            y = first + i - self.scroll_offset.y
            for start, end in changed_spans(before.text, after.text):
                self.refresh(Region(start, y, end - start, 1))
        return True

    def clear(self) -> ErrorLog:
        self._entries.clear()
        self._last_lines = 0
        self._unrendered, self._unrendered_lines = [], 0
        super().clear()
        return self
