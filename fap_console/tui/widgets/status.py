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


def status_fields(snapshot: Snapshot) -> StatusFields:
    rtt = snapshot.rtt
    if snapshot.link in (LinkState.DISCONNECTED, LinkState.FAULT):
        # No port: the last round trip and wire share would read as live figures.
        volatile = "RTT -- │ wire --"
    else:
        if snapshot.link is LinkState.NO_RESPONSE:
            volatile = "RTT -- (no reply)"  # what is still sent still fills the wire
        else:
            volatile = f"RTT {millis_text(rtt.last)}"
            if rtt.p99 is not None:
                volatile += f" (p99 {millis_text(rtt.p99)})"
        volatile += f" │ wire {snapshot.wire_share * 100:.0f}%"
    poll = f"poll {snapshot.poll_hz:g} Hz" if snapshot.polling else "poll off"
    writes = "fast write 0x05" if snapshot.fast_write else "single writes"
    capture = snapshot.capture_path or "off"
    home = os.path.expanduser("~")
    if capture.startswith(home + os.sep):
        capture = "~" + capture[len(home) :]
    steady = f"{poll} │ {writes}"
    if snapshot.capture_failed:
        return StatusFields(volatile, steady, f"FAILED: {snapshot.capture_failed}", True)
    return StatusFields(volatile, steady, capture)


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

    def show(self, snapshot: Snapshot, now: float) -> None:
        """Take the latest snapshot; `now` is the UI's monotonic time, for the throttle."""
        fields = status_fields(snapshot)
        old = self.fields
        if fields == old:
            return
        jitter_only = old is not None and (fields.steady, fields.capture) == (
            old.steady,
            old.capture,
        )
        if jitter_only and now - self._painted_at < self._period:
            return
        self._painted_at = now
        self.fields = fields

    def _line(self, fields: StatusFields | None) -> str:
        if fields is None:
            return ""
        if fields.capture_failed:
            return f" capture {fields.capture} │ {fields.volatile} │ {fields.steady}"
        head = f" {fields.volatile} │ {fields.steady} │ capture "
        room = self.size.width - len(head)
        capture = fields.capture
        if len(capture) > room:
            capture = "…" + capture[-(room - 1) :] if room > 1 else ""
        return head + capture

    def watch_fields(self, old: StatusFields | None, new: StatusFields | None) -> None:
        span = changed_span(self._line(old), self._line(new))
        if span is not None:
            self.refresh(Region(span[0], 0, span[1] - span[0], 1))

    def render(self) -> Text:
        text = Text(self._line(self.fields), no_wrap=True, overflow="crop", end="")
        if self.fields is not None and self.fields.capture_failed:
            text.stylize("bold red", 1, len(" capture ") + len(self.fields.capture))
        return text
