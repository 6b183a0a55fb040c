"""changed_span / changed_spans: painting only the reported columns of the new line over
the old one on a terminal gives exactly the new line (issue 8: column-true, not index-true)."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from fap_console.tui.widgets.textline import cells, changed_span, changed_spans

_line = st.text(alphabet="ab %│.0123456789漢▁▅…", max_size=30)


def _paint(old: str, new: str, spans: list[tuple[int, int]], width: int) -> list[str]:
    """A terminal row that showed `old`, after the columns in `spans` were repainted
    from `new` (textual renders the whole new line and sends only those columns)."""
    row = (cells(old) + [" "] * width)[:width]
    fresh = (cells(new) + [" "] * width)[:width]
    for start, end in spans:
        row[start:end] = fresh[start:end]
    return row


@given(_line, _line)
def test_one_span_repaints_every_column_that_changed(old: str, new: str) -> None:
    width = max(len(cells(old)), len(cells(new)))
    span = changed_span(old, new)
    spans = [] if span is None else [span]
    assert _paint(old, new, spans, width) == _paint(new, new, [], width)
    assert (span is None) == (cells(old) == cells(new))


@given(_line, _line, st.integers(1, 6))
def test_spans_repaint_every_column_that_changed(old: str, new: str, gap: int) -> None:
    width = max(len(cells(old)), len(cells(new)))
    spans = changed_spans(old, new, gap)
    assert _paint(old, new, spans, width) == _paint(new, new, [], width)
    assert all(a < b for a, b in spans)
    assert all(spans[i][1] <= spans[i + 1][0] for i in range(len(spans) - 1))


def test_the_cases_of_issue_8() -> None:
    # 'wire 8%' -> 'wire 10%': every column from the change on moved.
    old, new = " wire 8% │ poll 10 Hz │ single", " wire 10% │ poll 10 Hz │ single"
    assert changed_span(old, new) == (6, len(new))
    # A span never cuts a wide character in half.
    assert changed_span("a漢b", "a漢c") == (3, 4)
    assert changed_span("漢", "a漢") == (0, 3)
