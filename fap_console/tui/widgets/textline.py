"""TextLine: one line of text that, when it changes, repaints only the cells that changed.

Every repaint is bytes on the user's terminal; a read-back going from 175 to 178
should cost one cell, not the whole line.
"""

from __future__ import annotations

from rich.text import Text
from textual.geometry import Region
from textual.reactive import reactive
from textual.widget import Widget


def changed_span(old: str, new: str) -> tuple[int, int] | None:
    """`[start, end)` of the cells where two single-width lines differ; None if equal."""
    if old == new:
        return None
    start = 0
    limit = min(len(old), len(new))
    while start < limit and old[start] == new[start]:
        start += 1
    if len(old) != len(new):
        # A common tail has moved: every cell after `start` changed, up to the longer end
        # (a shorter line must also blank what the old one left beyond its end).
        return start, max(len(old), len(new))
    end = len(new)
    while end > start and old[end - 1] == new[end - 1]:
        end -= 1
    return start, end


def changed_spans(old: str, new: str, gap: int = 4) -> list[tuple[int, int]]:
    """Every `[start, end)` run of differing cells; runs closer than `gap` are joined.

    A log line whose time and count changed is two small spans, not the whole line.
    """
    width = max(len(old), len(new))
    old, new = old.ljust(width), new.ljust(width)
    spans: list[tuple[int, int]] = []
    x = 0
    while x < width:
        if old[x] == new[x]:
            x += 1
            continue
        start = x
        while x < width and old[x] != new[x]:
            x += 1
        if spans and start - spans[-1][1] < gap:
            spans[-1] = (spans[-1][0], x)
        else:
            spans.append((start, x))
    return spans


class TextLine(Widget):
    """A single line of plain text (no markup); subclasses may decorate it in `line`."""

    DEFAULT_CSS = """
    TextLine { height: 1; }
    """

    text: reactive[str] = reactive("", repaint=False)
    """What the line says."""

    def __init__(self, text: str = "", *, id: str | None = None, classes: str | None = None):
        super().__init__(id=id, classes=classes)
        self.set_reactive(TextLine.text, text)

    def line(self, text: str) -> str:
        """The cells shown for `text` (override to add fill or decoration)."""
        return text

    def watch_text(self, old: str, new: str) -> None:
        span = changed_span(self.line(old), self.line(new))
        if span is not None:
            start, end = span
            self.refresh(Region(start, 0, end - start, 1))

    def render(self) -> Text:
        return Text(self.line(self.text), no_wrap=True, overflow="crop", end="")
