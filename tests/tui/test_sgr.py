"""The pen (tui/sgr.py) draws what textual's own per-run SGR draws, with fewer bytes.

Each run of text textual writes as `ESC[<whole style>m text ESC[0m`; the pen writes only
the codes that differ from the run before. Both are fed to a VT emulator (pyte) for
the colours and the attributes it models, and to a small ECMA-48 reading of SGR for
every attribute rich has (pyte has no dim, conceal, frame...): the cells must be the
same, and the terminal's pen plain again after `finish`.
"""

from __future__ import annotations

import re

import pyte
from hypothesis import given, settings
from hypothesis import strategies as st
from rich.color import ColorSystem
from rich.style import Style
from textual.strip import Strip

from fap_console.tui.sgr import PLAIN, PenWriter, change, pen

ATTRIBUTES = (
    "bold", "dim", "italic", "underline", "blink", "blink2", "reverse", "conceal", "strike",
    "underline2", "frame", "encircle", "overline",
)  # fmt: skip
PYTE_ATTRIBUTES = ("bold", "italic", "underline", "blink", "reverse", "strike")
COLOURS = st.one_of(
    st.none(),
    st.sampled_from(["default", "red", "bright_blue", "color(214)", "color(233)", "#102030"]),
)
SYSTEMS = st.sampled_from([ColorSystem.STANDARD, ColorSystem.EIGHT_BIT, ColorSystem.TRUECOLOR])


def styles(names: tuple[str, ...]) -> st.SearchStrategy[Style | None]:
    return st.one_of(
        st.none(),
        st.builds(
            lambda fg, bg, flags: Style(color=fg, bgcolor=bg, **flags),
            COLOURS,
            COLOURS,
            st.fixed_dictionaries({n: st.sampled_from([None, True, False]) for n in names}),
        ),
    )


def runs(names: tuple[str, ...]) -> st.SearchStrategy[list[tuple[int, int, str, Style | None]]]:
    """(row, column, text, style): each run written after a cursor move, as the compositor does."""
    return st.lists(
        st.tuples(
            st.integers(0, 3),
            st.integers(0, 15),
            st.sampled_from(["a", "bc", "▲", "─┄"]),
            styles(names),
        ),  # fmt: skip
        min_size=1,
        max_size=12,
    )


def textual_bytes(drawn: list[tuple[int, int, str, Style | None]], system: ColorSystem) -> str:
    return "".join(
        f"\x1b[{y + 1};{x + 1}H"
        + (text if s is None else Strip.render_style(_fresh(s), text, system))
        for y, x, text, s in drawn
    )


def _fresh(style: Style) -> Style:
    """`style`, its ANSI codes not yet worked out. textual's `render_style` keeps the codes
    it first made on the Style object itself (rich's `_ansi`), whatever colour system asks
    next, and rich shares Style objects across the process (its `+` is cached): a 16-colour
    reference here left 16-colour codes on styles a later test's console drew in truecolour
    (that test then saw two colour systems on one screen)."""
    copy = style.copy()
    copy._ansi = None
    return copy


def pen_bytes(drawn: list[tuple[int, int, str, Style | None]], system: ColorSystem) -> str:
    writer = PenWriter(system)
    out = "".join(f"\x1b[{y + 1};{x + 1}H" + writer.run(text, s) for y, x, text, s in drawn)
    return out + writer.finish()


def on_pyte(data: str) -> tuple[list[list[pyte.screens.Char]], pyte.screens.Char]:
    screen = pyte.Screen(20, 4)
    pyte.Stream(screen).feed(data)
    return [[screen.buffer[y][x] for x in range(20)] for y in range(4)], screen.cursor.attrs


@settings(max_examples=300, deadline=None)
@given(drawn=runs(PYTE_ATTRIBUTES), system=SYSTEMS)
def test_the_pen_draws_the_cells_textual_draws(drawn, system) -> None:
    theirs, _ = on_pyte(textual_bytes(drawn, system))
    ours, left = on_pyte(pen_bytes(drawn, system))
    assert ours == theirs
    assert left == pyte.Screen(1, 1).cursor.attrs  # plain again for textual's next write


_ON = {"1": "bold", "2": "dim", "3": "italic", "4": "underline", "5": "blink", "6": "blink2"}
_ON |= {"7": "reverse", "8": "conceal", "9": "strike", "21": "underline2", "51": "frame"}
_ON |= {"52": "encircle", "53": "overline"}
_ENDS = {"22": {"bold", "dim"}, "23": {"italic"}, "24": {"underline", "underline2"}}
_ENDS |= {"25": {"blink", "blink2"}, "27": {"reverse"}, "28": {"conceal"}, "29": {"strike"}}
_ENDS |= {"54": {"frame", "encircle"}, "55": {"overline"}}


def ecma48(
    data: str, cols: int = 20, rows: int = 4
) -> tuple[dict[tuple[int, int], object], object]:
    """Each cell's (text, attributes, fg, bg) by ECMA-48's meaning of SGR; and the pen left."""
    cells: dict[tuple[int, int], object] = {}
    attrs: set[str] = set()
    fg: tuple[str, ...] = ()
    bg: tuple[str, ...] = ()
    y = x = 0
    for match in re.finditer(r"\x1b\[([\d;]*)([Hm])|([^\x1b])", data):
        if match.group(3):
            cells[y, x] = (match.group(3), frozenset(attrs), fg, bg)
            x += 1
            continue
        params = match.group(1).split(";") if match.group(1) else ["0"]
        if match.group(2) == "H":
            y, x = int(params[0]) - 1, int(params[1]) - 1
            continue
        i = 0
        while i < len(params):
            code = params[i]
            if code == "0":
                attrs, fg, bg = set(), (), ()
            elif code in _ON:
                attrs.add(_ON[code])
            elif code in _ENDS:
                attrs -= _ENDS[code]
            elif code in ("39", "49"):
                fg, bg = ((), bg) if code == "39" else (fg, ())
            elif code in ("38", "48"):
                size = 3 if params[i + 1] == "5" else 5
                colour = tuple(params[i : i + size])
                fg, bg = (colour, bg) if code == "38" else (fg, colour)
                i += size - 1
            else:  # 30-37, 90-97, 40-47, 100-107
                number = int(code)
                if 30 <= number <= 37 or 90 <= number <= 97:
                    fg = (code,)
                else:
                    bg = (code,)
            i += 1
    return cells, (frozenset(attrs), fg, bg)


@settings(max_examples=500, deadline=None)
@given(drawn=runs(ATTRIBUTES), system=SYSTEMS)
def test_every_attribute_ends_as_ecma48_says(drawn, system) -> None:
    theirs, _ = ecma48(textual_bytes(drawn, system))
    ours, left = ecma48(pen_bytes(drawn, system))
    assert ours == theirs
    assert left == (frozenset(), (), ())


def test_a_run_in_the_pen_already_set_costs_no_codes() -> None:
    track = Style(color="color(245)", bgcolor="color(234)")
    mark = Style(color="color(214)", bgcolor="color(234)", bold=True)
    writer = PenWriter(ColorSystem.EIGHT_BIT)
    assert writer.run("─", track) == "\x1b[38;5;245;48;5;234m─"
    assert writer.run("─", track) == "─"
    assert writer.run("▲", mark) == "\x1b[1;38;5;214m▲"  # the background stays
    assert writer.run("─", track) == "\x1b[22;38;5;245m─"
    assert writer.finish() == "\x1b[0m"
    assert writer.finish() == ""


def test_ending_bold_keeps_dim() -> None:
    system = ColorSystem.EIGHT_BIT
    colour = "color(214)"
    both = pen(Style(bold=True, dim=True, color=colour), system)
    dim = pen(Style(dim=True, color=colour), system)
    assert change(both, dim) == "\x1b[22;2m"
    assert change(pen(Style(bold=True, dim=True), system), pen(Style(dim=True), system)) == (
        "\x1b[0;2m"  # as short, and plainer
    )
    assert change(dim, PLAIN) == "\x1b[0m"
