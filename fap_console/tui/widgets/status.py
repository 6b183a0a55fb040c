"""StatusLine: round trip, wire share, poll rate, write mode and the capture file, on one line."""

from __future__ import annotations

import os
from dataclasses import dataclass

from rich.text import Text
from textual.geometry import Region
from textual.reactive import reactive
from textual.widget import Widget

from ...state import LinkState, Snapshot
from ..format import millis_text
from .textline import changed_span

VOLATILE_PERIOD = 1.0
"""Seconds between repaints caused only by round-trip or wire-share jitter."""


@dataclass(frozen=True)
class StatusFields:
    """What the line says, split into the jittery part and the rest."""

    volatile: str
    steady: str
    capture: str
    capture_failed: bool = False
    """The capture could not be made or stopped: said first, so no width hides it."""
    volatile_short: str = ""
    """`volatile` without the p99, for a narrow line ("" : the same as `volatile`)."""
    steady_short: str = ""
    """`steady` without the write mode when it is the default one ("" : the same)."""


def status_fields(snapshot: Snapshot) -> StatusFields:
    rtt = snapshot.rtt
    short = ""
    if snapshot.link in (LinkState.DISCONNECTED, LinkState.FAULT):
        # No port: the last round trip and wire share would read as live figures.
        volatile = "RTT -- │ wire --"
    else:
        wire = f" │ wire {snapshot.wire_share * 100:.0f}%"
        if snapshot.link is LinkState.NO_RESPONSE:
            volatile = "RTT -- (no reply)"  # what is still sent still fills the wire
        else:
            volatile = f"RTT {millis_text(rtt.last)}"
            if rtt.p99 is not None:
                short = volatile + wire
                volatile += f" (p99 {millis_text(rtt.p99)})"
        volatile += wire
    poll = f"poll {snapshot.poll_hz:g} Hz" if snapshot.polling else "poll off"
    writes = "fast write 0x05" if snapshot.fast_write else "single writes"
    capture = snapshot.capture_path or "off"
    home = os.path.expanduser("~")
    if capture.startswith(home + os.sep):
        capture = "~" + capture[len(home) :]
    steady = f"{poll} │ {writes}"
    steady_short = poll if not snapshot.fast_write else ""
    if snapshot.capture_failed:
        return StatusFields(volatile, steady, f"FAILED: {snapshot.capture_failed}", True)
    return StatusFields(volatile, steady, capture, False, short, steady_short)


DATE_CELLS = 8
"""A capture's name starts with its session's date, `20261222`: the part kept longest."""


def elide_middle(name: str, room: int) -> str:
    """`name` in `room` cells: its start (the session's date and time) and its end (the
    process and the extension) around an ellipsis; the date whole while it fits beside
    the ellipsis and a cell of the end (at 60 columns the even split cut it)."""
    if len(name) <= room:
        return name
    if room < 2:
        return ""
    keep = room - 1
    dated = DATE_CELLS if name[:DATE_CELLS].isdigit() else 0
    tail = min(len(name) // 3, keep // 2, max(1, keep - dated))
    return name[: keep - tail] + "…" + name[len(name) - tail :]


class StatusLine(Widget):
    """The status line. Jitter-only changes repaint at most every `period` seconds."""

    DEFAULT_CSS = """
    StatusLine { height: 1; background: $panel; color: $foreground; }
    """

    fields: reactive[StatusFields | None] = reactive(None, repaint=False)
    """The text shown; set through `show` so jitter is throttled."""

    def __init__(self, *, period: float = VOLATILE_PERIOD, id: str | None = None) -> None:
        super().__init__(id=id)
        self._period = period
        self._painted_at = float("-inf")
        self.deferred = False
        """The last `show` held a jitter-only change back: a later call must show it."""

    def show(self, snapshot: Snapshot, now: float, slack: float = 0.0) -> None:
        """Take the latest snapshot; `now` is the UI's monotonic time, for the throttle
        (`slack`: how early a periodic caller may come and still find the period over)."""
        fields = status_fields(snapshot)
        old = self.fields
        self.deferred = False
        if fields == old:
            return
        jitter_only = old is not None and (fields.steady, fields.capture) == (
            old.steady,
            old.capture,
        )
        if jitter_only and now + slack - self._painted_at < self._period:
            self.deferred = True
            return
        self._painted_at = now
        self.fields = fields

    def _line(self, fields: StatusFields | None) -> str:
        """The line at this width. The capture's file name is what finds the session again
        (`fap-console captures` lists them by it): its folder gives way first, then the
        p99 and the default write mode, and only then the middle of the name."""
        if fields is None:
            return ""
        if fields.capture_failed:
            return f" capture {fields.capture} │ {fields.volatile} │ {fields.steady}"
        name = os.path.basename(fields.capture)
        volatile_short = fields.volatile_short or fields.volatile
        steady_short = fields.steady_short or fields.steady
        for volatile, steady, capture in (
            (fields.volatile, fields.steady, fields.capture),
            (fields.volatile, fields.steady, name),
            (volatile_short, fields.steady, name),
            (volatile_short, steady_short, name),
        ):
            line = f" {volatile} │ {steady} │ capture {capture}"
            if len(line) <= self.size.width:
                return line
        head = f" {volatile_short} │ {steady_short} │ capture "
        return head + elide_middle(name, self.size.width - len(head))

    def watch_fields(self, old: StatusFields | None, new: StatusFields | None) -> None:
        span = changed_span(self._line(old), self._line(new))
        if span is not None:
            self.refresh(Region(span[0], 0, span[1] - span[0], 1))

    def render(self) -> Text:
        text = Text(self._line(self.fields), no_wrap=True, overflow="crop", end="")
        if self.fields is not None and self.fields.capture_failed:
            text.stylize("bold red", 1, len(" capture ") + len(self.fields.capture))
        return text
