"""The replay's timeline draws each mark where its time falls on the bar, an error over
an arming over a disarm over a control change in a cell, whatever the bar's width, and as
the marks grow while the capture is indexed (laid out by bisection over the marks' sorted
times, issue 18: a pass over an hour's 10,638 marks at each change of width cost ~10 ms)."""

from __future__ import annotations

from dataclasses import dataclass, field

from hypothesis import given, settings
from hypothesis import strategies as st

from fap_console.replay.index import Mark
from fap_console.tui.replay import timeline

GLYPHS = {"control": "◆", "disarm": "▼", "arm": "▲", "error": "!"}


@dataclass(eq=False)
class Stub:
    """What `timeline` reads of a player."""

    start: float
    end: float
    marks: list[Mark] = field(default_factory=list)
    position: float = 0.0
    speed: float = 1.0
    playing: bool = False
    seeking: bool = False
    indexing: float | None = None
    failure: Exception | None = None
    closed: bool = True


def drawn(player: Stub, width: int) -> str:
    """The bar as a pass over every mark of each kind draws it."""
    text = timeline(player, width).plain  # type: ignore[arg-type]  # a stand-in player
    head, rest = text.split(" ", 2)[:2], text.split(" ", 2)[2]
    bar = rest[: rest.rindex(" ")]
    cells, span = len(bar), player.end - player.start
    expect = ["─"] * cells

    def cell(t: float) -> int:
        return 0 if span <= 0 else min(cells - 1, max(0, int((t - player.start) / span * cells)))

    for kind in GLYPHS:  # in drawing order
        for m in player.marks:
            if m.kind == kind:
                expect[cell(m.t)] = GLYPHS[kind]
    expect[cell(player.position)] = "●"
    assert bar == "".join(expect), (head, bar, "".join(expect))
    return bar


times = st.floats(-50, 4000, allow_nan=False)
marks = st.lists(st.builds(Mark, times, st.sampled_from(list(GLYPHS)), st.just("")))


@settings(max_examples=60, deadline=None)
@given(
    st.sampled_from([0.0, 1_700_000_000.25]),
    st.sampled_from([0.0, 0.5, 7.3, 3600.0]),
    marks,
    marks,
    st.lists(st.integers(30, 140), min_size=1, max_size=4),
    times,
)
def test_marks_fall_where_their_time_is_at_any_width_as_they_grow(
    start: float,
    span: float,
    first: list[Mark],
    later: list[Mark],
    widths: list[int],
    at: float,
) -> None:
    shift = [Mark(start + m.t, m.kind, m.text) for m in first]
    player = Stub(start, start + span, shift, position=start + at)
    for width in widths:
        drawn(player, width)
    player.marks.extend(Mark(start + m.t, m.kind, m.text) for m in later)  # indexed on
    player.seeking = True  # a wider head: a narrower bar
    for width in widths:
        drawn(player, width)


def test_an_error_is_drawn_over_a_control_change_in_its_cell() -> None:
    player = Stub(0.0, 100.0, [Mark(50.0, "error", ""), Mark(50.1, "control", "")])
    assert "!" in drawn(player, 80) and "◆" not in drawn(player, 80)
