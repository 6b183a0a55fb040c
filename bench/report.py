"""Shared output for the benchmarks: an aligned table for people and one JSON line for tools."""

from __future__ import annotations

import json
import platform
import sys
from collections.abc import Sequence
from typing import Any


def table(title: str, headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> None:
    """Print rows under headers, columns aligned (plain text: benchmarks run in CI logs too)."""
    cells = [[str(h) for h in headers]] + [[_cell(v) for v in row] for row in rows]
    widths = [max(len(row[i]) for row in cells) for i in range(len(headers))]
    print(title)
    for n, row in enumerate(cells):
        print(
            "  "
            + "  ".join(
                c.rjust(w) if n and i else c.ljust(w)
                for i, (c, w) in enumerate(zip(row, widths, strict=True))
            )
        )
        if n == 0:
            print("  " + "  ".join("-" * w for w in widths))
    sys.stdout.flush()


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:,.3f}" if abs(value) < 100 else f"{value:,.0f}"
    return str(value)


def emit(bench: str, ratios: dict[str, float], **details: Any) -> None:
    """The machine-readable line: `{"bench": ..., "ratios": {...}, "pass": bool, ...}`."""
    line = {
        "bench": bench,
        "ratios": {k: round(v, 4) for k, v in ratios.items()},
        **details,
        "python": platform.python_version(),
    }
    print(json.dumps(line))
    sys.stdout.flush()
