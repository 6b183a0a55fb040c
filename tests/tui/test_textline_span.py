"""`changed_span`: repainting only its cells turns the old line into the new one."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from fap_console.tui.widgets.textline import changed_span

LINES = st.text(alphabet="ab │-", max_size=24)


def _repaint(old: str, new: str) -> str:
    """The screen after painting `new` over `old` in only the span's cells."""
    width = max(len(old), len(new))
    screen, fresh = list(old.ljust(width)), new.ljust(width)
    span = changed_span(old, new)
    if span is not None:
        start, end = span
        screen[start:end] = fresh[start:end]
    return "".join(screen)


@given(LINES, LINES)
def test_the_span_covers_every_changed_cell(old: str, new: str) -> None:
    assert _repaint(old, new) == new.ljust(max(len(old), len(new)))


def test_a_shorter_line_with_the_same_tail_blanks_the_old_end() -> None:
    # The status line after a fault: the live figures shrink to "--", the tail is the same.
    old = " RTT 12.0 ms │ wire 5% │ poll 10 Hz │ single writes"
    new = " RTT -- │ wire -- │ poll off │ single writes"
    start, end = changed_span(old, new)
    assert end == len(old) and start == old.index("12")
