"""TextLine: one line of text that, when it changes, repaints only the cells that changed.

Every repaint is bytes on the user's terminal; a read-back going from 175 to 178
should cost one cell, not the whole line.
"""

from __future__ import annotations

from rich.cells import cell_len
from rich.text import Text
from textual.geometry import Region
from textual.reactive import reactive
from textual.widget import Widget

_PAD = "\0"
"""What a column past a line's end is compared as: never equal to a character, so a
line that got shorter repaints the columns it no longer covers."""


def cells(text: str) -> list[str]:
    """`text` as the terminal shows it: one entry per screen column. A wide character
    fills its second column with "", a zero-width one joins the column before it."""
    out: list[str] = []
    for char in text:
        width = cell_len(char)
        if width == 0 and out:
            out[-1] += char
            continue
        out.append(char)
        if width == 2:
            out.append("")
    return out


def _columns(old: str, new: str) -> tuple[list[str], list[str]]:
    a, b = cells(old), cells(new)
    width = max(len(a), len(b))
    return a + [_PAD] * (width - len(a)), b + [_PAD] * (width - len(b))


def _whole(a: list[str], b: list[str], start: int, end: int) -> tuple[int, int]:
    """Widen `[start, end)` so no wide character is cut in half, in either line."""
    while start > 0 and (a[start] == "" or b[start] == ""):
        start -= 1
    while end < len(a) and (a[end] == "" or b[end] == ""):
        end += 1
    return start, end


def changed_span(old: str, new: str) -> tuple[int, int] | None:
    """`[start, end)` of the screen columns where two lines differ; None if equal.

    Compared column by column, not character by character: when a field changes
    length every column after it moves, so all of them are in the span (a suffix
    common to both strings is not common to both screens).
    """
    a, b = _columns(old, new)
    diff = [x for x, (p, q) in enumerate(zip(a, b, strict=True)) if p != q]
    if not diff:
        return None
    return _whole(a, b, diff[0], diff[-1] + 1)


def changed_spans(old: str, new: str, gap: int = 4) -> list[tuple[int, int]]:
    """Every `[start, end)` run of differing columns; runs closer than `gap` are joined.

    A log line whose time and count changed is two small spans, not the whole line.
    """
    a, b = _columns(old, new)
    spans: list[tuple[int, int]] = []
    x, width = 0, len(a)
    while x < width:
        if a[x] == b[x]:
            x += 1
            continue
        start = x
        while x < width and a[x] != b[x]:
            x += 1
        span = _whole(a, b, start, x)
        x = max(x, span[1])
        if spans and span[0] - spans[-1][1] < gap:
            spans[-1] = (spans[-1][0], span[1])
        else:
            spans.append(span)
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
