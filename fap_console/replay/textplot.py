"""A plot in text, for a terminal over SSH: per servo a grid of cells, 0-255 bottom to top,
with the control bands and the errors on a line below it. No dependency."""

from __future__ import annotations

from .series import PlotData, Series, ServoSeries

BAND_CHAR = {"AUTOPILOT": "A", "SAFETY PILOT": "S", "UNKNOWN": "?"}
KEY = (
    "key: # read-back   o echoed   + commanded (sent);  "
    "A AUTOPILOT  S SAFETY PILOT  ? UNKNOWN  ! error"
)
_MARKS = (("readback", "#"), ("echoed", "o"), ("commanded", "+"))
"""Drawn in this order: a later mark covers an earlier one in the same cell."""


def _column(t: float, seconds: float, width: int) -> int:
    if seconds <= 0:
        return 0
    return min(width - 1, max(0, int(t / seconds * width)))


def _grid(servo: ServoSeries, seconds: float, width: int, height: int) -> list[list[str]]:
    grid = [[" "] * width for _ in range(height)]
    for name, mark in _MARKS:
        series: Series = getattr(servo, name)
        for t, v in zip(series.t, series.v, strict=True):
            row = height - 1 - min(height - 1, v * height // 256)
            grid[row][_column(t, seconds, width)] = mark
    return grid


def band_line(data: PlotData, width: int) -> str:
    cells = [" "] * width
    for band in data.bands:
        a, b = _column(band.start, data.seconds, width), _column(band.end, data.seconds, width)
        for c in range(a, b + 1):
            cells[c] = BAND_CHAR[band.control.value]
    return "".join(cells)


def error_line(data: PlotData, width: int) -> str:
    cells = [" "] * width
    for t, _ in data.errors:
        cells[_column(t, data.seconds, width)] = "!"
    return "".join(cells)


def text_plot(
    data: PlotData, servos: list[int], title: str, width: int = 64, height: int = 8
) -> str:
    """The whole plot as lines of text (`width` cells of time per servo)."""
    lines = [title, KEY]
    axis = f"{'':5}0 s{'':{max(0, width - 10)}}{data.seconds:6.1f} s"
    for number in servos:
        servo = data.servos[number - 1]
        lines.append(f"servo {number} ({servo.name})")
        for i, row in enumerate(_grid(servo, data.seconds, width, height)):
            label = "255" if i == 0 else ("  0" if i == height - 1 else "   ")
            lines.append(f"{label} |{''.join(row)}|")
        lines.append(f"ctl |{band_line(data, width)}|")
        lines.append(f"err |{error_line(data, width)}|")
        lines.append(axis)
    return "\n".join(lines)
