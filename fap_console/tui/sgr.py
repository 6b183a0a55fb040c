"""Pen: the terminal's drawing style as state, changed by only the codes that differ.

Textual writes every run of text as `ESC[` its whole style `m`, the text, then `ESC[0m`:
a read-back mark moving one cell cost 19 bytes of colour and 4 of reset around its 3
bytes of glyph, and the cell it left the same again (issue 19: two thirds of what the
console wrote with the sticks moving was SGR). A terminal keeps its pen between
writes and cursor moves, so a run in the style already set needs no codes at all, and
one that differs in its colour alone needs only that colour. `PenWriter` writes a
sequence of runs that way; it starts from, and `finish` leaves, the plain pen (every
attribute off, the terminal's own colours), which is what the rest of textual's output
assumes.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

from rich.color import ColorSystem
from rich.style import Style

_ATTRIBUTES = (
    ("bold", "1"),
    ("dim", "2"),
    ("italic", "3"),
    ("underline", "4"),
    ("blink", "5"),
    ("blink2", "6"),
    ("reverse", "7"),
    ("conceal", "8"),
    ("strike", "9"),
    ("underline2", "21"),
    ("frame", "51"),
    ("encircle", "52"),
    ("overline", "53"),
)
"""Rich's attributes and their SGR codes, in textual's order (its `SGR_STYLES`)."""
_OFF = {
    "1": "22",
    "2": "22",
    "3": "23",
    "4": "24",
    "21": "24",
    "5": "25",
    "6": "25",
    "7": "27",
    "8": "28",
    "9": "29",
    "51": "54",
    "52": "54",
    "53": "55",
}
"""The code that ends each attribute. Some end two at once (22: bold and dim), so the
one of the pair that stays is set again after it."""
_ORDER = {code: n for n, (_, code) in enumerate(_ATTRIBUTES)}


@dataclass(frozen=True)
class Pen:
    """What the terminal draws with: its attributes' codes, and its colours' codes
    (empty: the terminal's own colour)."""

    attributes: frozenset[str] = frozenset()
    fg: tuple[str, ...] = ()
    bg: tuple[str, ...] = ()

    def codes(self) -> list[str]:
        return [*sorted(self.attributes, key=_ORDER.__getitem__), *self.fg, *self.bg]


PLAIN = Pen()


@lru_cache(maxsize=4096)  # the console draws with a few dozen styles, each many times a second
def pen(style: Style, color_system: ColorSystem) -> Pen:
    """The pen textual draws `style` with (its `Strip.render_ansi`, as state)."""
    attributes = frozenset(code for name, code in _ATTRIBUTES if getattr(style, name))
    fg: tuple[str, ...] = ()
    bg: tuple[str, ...] = ()
    if style.color is not None:
        fg = style.color.downgrade(color_system).get_ansi_codes(foreground=True)
    if style.bgcolor is not None:
        bg = style.bgcolor.downgrade(color_system).get_ansi_codes(foreground=False)
    # The default colour's code is the same as no colour after a reset.
    return Pen(attributes, () if fg == ("39",) else fg, () if bg == ("49",) else bg)


@lru_cache(maxsize=4096)  # a repaint changes between the same few pens again and again
def change(old: Pen, new: Pen) -> str:
    """The shortest SGR sequence that turns pen `old` into `new` ("" when they are one)."""
    if old == new:
        return ""
    if new == PLAIN:
        return "\x1b[0m"
    ending = {_OFF[code] for code in old.attributes - new.attributes}
    codes = sorted(ending, key=int)
    # An ending code may end an attribute `new` keeps (22 ends bold and dim): set it again.
    starting = [a for a in new.attributes if a not in old.attributes or _OFF[a] in ending]
    codes += sorted(starting, key=_ORDER.__getitem__)
    if new.fg != old.fg:
        codes += new.fg or ("39",)
    if new.bg != old.bg:
        codes += new.bg or ("49",)
    fresh = ["0", *new.codes()]
    shorter = min(codes, fresh, key=lambda c: len(";".join(c)))
    return f"\x1b[{';'.join(shorter)}m"


class PenWriter:
    """Writes runs of styled text as terminal sequences, each run changing the pen only
    as far as its style differs from the run before (cursor moves in between keep it)."""

    def __init__(self, color_system: ColorSystem) -> None:
        self._system = color_system
        self._pen = PLAIN

    def run(self, text: str, style: Style | None) -> str:
        """`text` in `style` (None: the plain pen, as textual draws an unstyled run)."""
        new = PLAIN if style is None else pen(style, self._system)
        codes = change(self._pen, new)
        self._pen = new
        if style is not None and style.link:
            return f"{codes}\x1b]8;id={style.link_id};{style.link}\x1b\\{text}\x1b]8;;\x1b\\"
        return codes + text

    def finish(self) -> str:
        """Back to the plain pen, what textual's other output expects to find."""
        codes = change(self._pen, PLAIN)
        self._pen = PLAIN
        return codes
