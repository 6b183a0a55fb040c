"""TrafficPane: TX/RX bytes in hex with each frame decoded, bounded, shown on demand."""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

from rich.text import Text
from textual.widgets import RichLog

from ...events import ClientEvent, Traffic
from ...protocol.words import frame_hex
from ..format import clock_time, describe_frame

MAX_LINES = 1000
"""Lines kept, whether the pane is open or not (the capture file keeps everything)."""
_DIR_COLOUR = {"tx": "cyan", "rx": "green"}


def traffic_line(event: Traffic) -> Text:
    """`12:00:00.123 TX 00 80 AA       set servo 1 = 128`."""
    # Each gap ends the run before it (see errorlog.entry_text: SVG exports).
    text = Text(no_wrap=True, overflow="ellipsis", end="")
    text.append(clock_time(event.t) + " ", "dim")
    text.append("TX " if event.dir == "tx" else "RX ", "bold " + _DIR_COLOUR[event.dir])
    text.append(f"{frame_hex(event.data):<15} ")
    meaning = describe_frame(event.frame)
    if meaning:
        text.append(meaning, "italic")
    return text


class TrafficPane(RichLog):
    """Frames each way. Keeps its own bounded history and writes to the screen only while shown."""

    DEFAULT_CSS = """
    TrafficPane { height: 1fr; overflow-x: hidden; }
    """

    def __init__(self, *, id: str | None = None) -> None:
        super().__init__(max_lines=MAX_LINES, min_width=20, wrap=False, markup=False, id=id)
        self.can_focus = False
        self.border_title = "Traffic (t hides)"
        self._history: deque[Traffic] = deque(maxlen=MAX_LINES)
        """The frames, made into lines only when shown: closed (the default), the pane
        costs no formatting per frame (issue 19)."""

    def add_events(self, events: Iterable[ClientEvent]) -> None:
        frames = [e for e in events if isinstance(e, Traffic)]
        if not frames:
            return
        self._history.extend(frames)
        if self.display:
            for frame in frames:
                self.write(traffic_line(frame))

    @property
    def is_open(self) -> bool:
        return bool(self.display)

    def set_open(self, open: bool) -> None:
        """Show or hide the pane; on showing, replay the history kept while hidden."""
        if open == self.is_open:
            return
        self.display = open
        # A hidden RichLog would queue every write until it has a size: replay instead.
        if open:
            self.clear()
            for frame in self._history:
                self.write(traffic_line(frame))

    def reset(self) -> None:
        self._history.clear()
        self.clear()
