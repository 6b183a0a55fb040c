"""ErrorLog: timestamped errors and state changes, bounded, with counts by kind in its title."""

from __future__ import annotations

from collections.abc import Iterable
from typing import ClassVar

from rich.segment import Segment
from rich.text import Text
from textual.geometry import Region
from textual.strip import Strip
from textual.widgets import RichLog

from ...events import ArmChanged, ClientEvent, ControlChanged, LinkChanged, Problem
from ...state import ErrorKind, Snapshot
from ..format import clock_time, shorten
from .textline import TextLine, changed_spans

MAX_LINES = 500
"""Lines kept; older ones scroll away (the capture file keeps everything)."""

_ORDER = {kind: i for i, kind in enumerate(ErrorKind)}


def count_title(snapshot: Snapshot) -> str:
    """`Log: timeout 2 · checksum (0xFD) 1`, the counts the client keeps, in a fixed order."""
    counts = sorted(
        ((kind, n) for kind, n in snapshot.counters.errors.items() if n),
        key=lambda item: _ORDER.get(item[0], len(_ORDER)),
    )
    if not counts:
        return "Log: no errors"
    return "Log: " + " · ".join(f"{kind.value} {n}" for kind, n in counts)


_SELF_EXPLAINED = frozenset({ErrorKind.GARBAGE})
"""Kinds whose messages say what they are ("skipped 2 bytes: 3c 99") without the kind's name."""


def event_entry(event: ClientEvent) -> tuple[float, str, str] | None:
    """(time, text, kind) of the log entry for a client event; None if the log skips it."""
    match event:
        case Problem(t=t, kind=kind, message=message):
            if kind.value in message or kind in _SELF_EXPLAINED:
                body = message
            else:
                body = f"{kind.value}: {message}"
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


def entry_text(t: float, body: str, kind: str, repeats: int = 1) -> Text:
    """`12:00:00.123 body`, and ` (×N)` when the same entry came N times in a row.

    Each gap ends the run before it: an SVG export (a screenshot) draws a run that
    starts with a space without it, gluing the time to the text."""
    text = Text(overflow="fold", end="")
    text.append(clock_time(t) + " ", "dim")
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

    def line(self, text: str) -> str:
        return f"─{text}".ljust(self.size.width, "─")

    def render(self) -> Text:
        rule = self.get_component_rich_style("log-title--rule")
        line = Text(self.line(self.text), no_wrap=True, overflow="crop", end="")
        line.stylize(rule, 0, 1)
        line.stylize(rule, 1 + len(self.text))
        return line


class ErrorLog(RichLog):
    """The console's log pane. Long entries wrap; the same entry again and again (a probe
    refused every half second) stays one line with a count. Not focusable: keys always
    reach the sliders."""

    DEFAULT_CSS = """
    ErrorLog { height: 1fr; overflow-x: hidden; }
    """

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(max_lines=MAX_LINES, min_width=20, wrap=True, markup=False, id=id)
        self.can_focus = False
        self.title_line = LogTitle("Log: no errors")
        """Where the counts go; the app places it above the log."""
        self._last: tuple[str, str] | None = None
        self._repeats = 0
        self._last_lines = 0
        self._last_problem = ""
        self.aliases: tuple[tuple[str, str], ...] = ()
        """Long names (the port URL) and what to call them instead."""

    def show(self, snapshot: Snapshot) -> None:
        """Update the counts in the title line if they changed."""
        self.title_line.text = count_title(snapshot)

    def add_events(self, events: Iterable[ClientEvent]) -> None:
        for event in events:
            if isinstance(event, LinkChanged) and event.detail == self._last_problem:
                # The disconnect itself was just logged with this reason: say it once.
                event = LinkChanged(event.t, event.state)
            if isinstance(event, Problem):
                self._last_problem = event.message
            entry = event_entry(event)
            if entry is not None:
                self.add(*entry)

    def note(self, t: float, message: str) -> None:
        """A line from the console itself (e.g. a refused key), not from the client."""
        self.add(t, message, "log-note")

    def add(self, t: float, body: str, kind: str) -> None:
        """Append an entry, or count it on the last line if it is the same again."""
        body = shorten(body, self.aliases)
        if self._last == (body, kind) and self._size_known and self._last_lines:
            self._repeats += 1
            if self._rewrite_last(entry_text(t, body, kind, self._repeats)):
                return
            # It needs another number of lines now: drop it and write it again.
            del self.lines[-self._last_lines :]
            self._line_cache.clear()
        else:
            self._last, self._repeats = (body, kind), 1
        before, start = len(self.lines), self._start_line
        # Wrap at the pane's own width (RichLog would measure against the console's).
        width = self.scrollable_content_region.width if self._size_known else None
        self.write(entry_text(t, body, kind, self._repeats), width=width or None)
        self._last_lines = (len(self.lines) - before) + (self._start_line - start)

    def _strips(self, text: Text, width: int) -> list[Strip]:
        options = self.app.console.options.update_width(width)
        lines = Segment.split_lines(self.app.console.render(text, options))
        strips = Strip.from_lines(list(lines))
        for strip in strips:
            strip.adjust_cell_length(width)
        return strips

    def _rewrite_last(self, text: Text) -> bool:
        """Put `text` in place of the last entry and repaint only its lines, if it fits."""
        width = self.scrollable_content_region.width
        strips = self._strips(text, width) if width else []
        n = self._last_lines
        if len(strips) != n or len(self.lines) < n:
            return False
        first = len(self.lines) - n
        old = self.lines[-n:]
        self.lines[-n:] = strips
        self._line_cache.clear()
        # Repaint only what changed (the time and the count), line by line.
        for i, (before, after) in enumerate(zip(old, strips, strict=True)):
            y = first + i - self.scroll_offset.y
            for start, end in changed_spans(before.text, after.text):
                self.refresh(Region(start, y, end - start, 1))
        return True

    def clear(self) -> ErrorLog:
        self._last, self._repeats, self._last_lines = None, 0, 0
        super().clear()
        return self
