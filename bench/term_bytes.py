"""Where a console's terminal bytes go: per screen row, and per kind of byte.

`breakdown(data)` walks what the console wrote (textual's output: absolute cursor
moves `ESC [ row ; col H`, SGR `ESC [ ... m`, other control sequences, and text)
and charges each byte to the screen row the cursor is on when it is written
(a cursor move to its target row). Kinds:

- `move`: cursor positioning (CUP `H`, and the relative moves A-G);
- `sgr`: colour and style (`m`);
- `other`: any other escape (synchronized output `?2026h/l`, cursor show/hide...);
- `text`: the characters drawn (UTF-8 bytes: a box-drawing or block glyph is 3);
- `cells`: not bytes: how many screen cells those characters cover.

A row of -1 is what was written before the first cursor move.
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field

from rich.cells import cell_len

_ESCAPE = re.compile(rb"\x1b(?:\[[0-?]*[ -/]*[@-~]|\][^\x07\x1b]*(?:\x07|\x1b\\)|[@-Z\\-_])")
_CUP = re.compile(rb"\x1b\[(\d*)(?:;(\d*))?H")
KINDS = ("move", "sgr", "other", "text", "cells")


@dataclass
class Breakdown:
    rows: dict[int, Counter[str]] = field(default_factory=dict)
    writes: Counter[int] = field(default_factory=Counter)
    """Per row, how many times the cursor was moved onto it (a span written)."""

    def add(self, row: int, kind: str, n: int) -> None:
        self.rows.setdefault(row, Counter())[kind] += n

    def total(self, kind: str | None = None) -> int:
        kinds = [k for k in KINDS if k != "cells"] if kind is None else [kind]
        return sum(c[k] for c in self.rows.values() for k in kinds)


def breakdown(data: bytes) -> Breakdown:
    out = Breakdown()
    row = -1
    pos = 0
    for match in _ESCAPE.finditer(data):
        _text(out, row, data[pos : match.start()])
        seq = match.group()
        pos = match.end()
        cup = _CUP.fullmatch(seq)
        if cup is not None:
            row = int(cup.group(1) or 1) - 1
            out.writes[row] += 1
            out.add(row, "move", len(seq))
        elif seq.endswith(b"m") and seq.startswith(b"\x1b["):
            out.add(row, "sgr", len(seq))
        elif seq[-1:] in b"ABCDEFG" and seq.startswith(b"\x1b["):
            out.add(row, "move", len(seq))
        else:
            out.add(row, "other", len(seq))
    _text(out, row, data[pos:])
    return out


def _text(out: Breakdown, row: int, chunk: bytes) -> None:
    if not chunk:
        return
    # textual writes "\n" between rows of a partial update; it moves no cursor that counts.
    out.add(row, "text", len(chunk))
    out.add(row, "cells", cell_len(chunk.decode("utf-8", "replace").replace("\n", "")))


def rows_table(data: bytes, seconds: float) -> list[list[str]]:
    """Per row, top to bottom, then all rows: B/s of each kind and the spans a second
    (cursor moves onto the row: ESC[nC along a row is not one)."""
    result = breakdown(data)
    lines = []
    for row, counts in sorted(result.rows.items()):
        total = sum(counts[k] for k in KINDS if k != "cells")
        lines.append(
            [
                str(row),
                f"{total / seconds:.0f}",
                *(f"{counts[k] / seconds:.0f}" for k in KINDS),
                f"{result.writes[row] / seconds:.1f}",
            ]
        )
    total = result.total()
    lines.append(
        [
            "all",
            f"{total / seconds:.0f}",
            *(f"{result.total(k) / seconds:.0f}" for k in KINDS),
            f"{sum(result.writes.values()) / seconds:.1f}",
        ]
    )
    return lines


ROWS_HEADERS = ["row", "B/s", *(f"{k}/s" for k in KINDS), "spans/s"]
