"""ErrorLog: timestamped errors and state changes, bounded, with counts by kind in its title."""

from __future__ import annotations

from collections.abc import Iterable

from rich.text import Text
from textual.widgets import RichLog

from ...events import ArmChanged, ClientEvent, ControlChanged, LinkChanged, Problem
from ...state import ErrorKind, Snapshot
from ..format import clock_time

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


def event_line(event: ClientEvent) -> Text | None:
    """The log line for a client event, or None for events the log does not show."""
    match event:
        case Problem(t=t, kind=kind, message=message):
            body = message if message.startswith(kind.value) else f"{kind.value}: {message}"
            return _line(t, body, "log-error")
        case ControlChanged(t=t, old=old, new=new):
            return _line(t, f"control {old.value} → {new.value}", "log-control")
        case LinkChanged(t=t, state=state, detail=detail):
            return _line(t, f"link {state.value}" + (f": {detail}" if detail else ""), "log-link")
        case ArmChanged(t=t, state=state, reason=reason):
            return _line(t, state.value + (f" ({reason})" if reason else ""), "log-arm")
    return None


_STYLES = {
    "log-error": "bold red",
    "log-control": "bold yellow",
    "log-link": "cyan",
    "log-arm": "bold magenta",
    "log-note": "",
}


def _line(t: float, body: str, kind: str) -> Text:
    text = Text(no_wrap=True, overflow="ellipsis", end="")
    text.append(clock_time(t), "dim")
    text.append(" ")
    text.append(body, _STYLES[kind])
    return text


class ErrorLog(RichLog):
    """The console's log pane. Not focusable: keys always reach the sliders."""

    DEFAULT_CSS = """
    ErrorLog { height: 1fr; overflow-x: hidden; }
    """

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(max_lines=MAX_LINES, min_width=20, wrap=False, markup=False, id=id)
        self.can_focus = False
        self._title: str | None = None

    def show(self, snapshot: Snapshot) -> None:
        """Update the counts in the title if they changed."""
        title = count_title(snapshot)
        if title != self._title:
            self._title = title
            self.border_title = title

    def add_events(self, events: Iterable[ClientEvent]) -> None:
        for event in events:
            line = event_line(event)
            if line is not None:
                self.write(line)

    def note(self, t: float, message: str) -> None:
        """A line from the console itself (e.g. a refused key), not from the client."""
        self.write(_line(t, message, "log-note"))
