"""What reaches the terminal in colour, read by a VT emulator (pyte) from the real console on a
pseudo-terminal: every kind of log line under NO_COLOR (the terminal's own foreground on its
own background, nothing greyed) and with 16 colours (each kind its own ANSI colour, never
dark on dark)."""

from __future__ import annotations

from pathlib import Path

import pyte
import pytest
from pty_console import Terminal, start_console, stop, unlock_throttle, wait
from pty_screen import Screen

pytestmark = pytest.mark.pty

ROWS, COLS = 40, 100
"""Tall enough that the log holds every line this test makes without scrolling."""

KINDS = {
    "link": "link CONNECTED",
    "arm": "ARMED (armed: sending failsafe values first)",
    "control": "control AUTOPILOT → SAFETY PILOT",
    "note": "emulator: switch set to manual",
    "error": "board refused servo 1 = 128",
}
"""A line of each kind the log draws (notes are the console's own)."""
SIXTEEN = {
    "default", "black", "red", "green", "brown", "blue", "magenta", "cyan", "white",
    *(f"bright{c}" for c in ("black", "red", "green", "yellow", "blue", "magenta", "cyan",
                             "white")),
}  # fmt: skip
"""pyte's names for the 16 ANSI colours (brown is yellow's)."""


Grid = list[list[pyte.screens.Char]]


def console_screen(tmp_path: Path, **env: str) -> Grid:
    """The console's screen (every cell) after a run that logs one line of every kind."""
    term = Terminal(ROWS, COLS)
    term.start()
    unset = ["COLORTERM"] + ([] if "NO_COLOR" in env else ["NO_COLOR"])
    argv = ["-m", "fap_console.cli", "--port", "fapemu://?baud=0", "--no-record"]
    proc = start_console(term, argv, tmp_path, unset=unset, **env)
    view = Screen(term, COLS, ROWS)
    shows = view.has

    try:
        wait(lambda: shows(KINDS["link"]), "link CONNECTED")
        term.press(b"a")
        wait(lambda: shows("Press y to arm"), "the arm question")
        term.press(b"y")
        wait(lambda: shows(KINDS["arm"]), "ARMED in the log")
        unlock_throttle(term)
        term.press(b"m")  # the safety pilot takes over; a servo command reveals it
        wait(lambda: shows(KINDS["note"]), "the console's note")
        term.press(b"1c")
        try:
            wait(lambda: shows(KINDS["error"]) and shows(KINDS["control"]), "the refusal")
        except AssertionError as e:
            raise AssertionError(f"{e}; the screen:\n" + "\n".join(view.lines())) from None
        grid = [[view.screen.buffer[y][x] for x in range(COLS)] for y in range(ROWS)]
        term.press(b"q")
        wait(lambda: proc.poll() is not None, "the console to quit")
    finally:
        stop(proc, term)
    return grid


def cells_of(grid: Grid, text: str) -> list[pyte.screens.Char]:
    """The cells of the log line that shows `text`: its time and its words."""
    for row in grid:
        line = "".join(c.data for c in row)
        at = line.find(text)
        if at >= 0:
            start = line.rfind(" ", 0, max(0, at - 1)) - 12  # the time before it
            return row[max(0, start) : at + len(text)]
    raise AssertionError(f"{text!r} is not on the screen")


def test_no_color_draws_every_log_line_in_the_terminals_own_colours(tmp_path: Path) -> None:
    screen = console_screen(tmp_path, TERM="xterm-256color", NO_COLOR="1")
    for kind, text in KINDS.items():
        cells = cells_of(screen, text)
        colours = {(c.fg, c.bg) for c in cells}
        assert colours == {("default", "default")}, f"{kind}: {colours}"
        assert not any(c.reverse for c in cells), kind
    # Where meaning needs it, bold: errors, arming and control changes.
    for kind in ("error", "arm", "control"):
        assert all(c.bold for c in cells_of(screen, KINDS[kind])[-len(KINDS[kind]) :]), kind
    # And nowhere on the screen a colour of its own.
    everywhere = {(c.fg, c.bg) for row in screen for c in row}
    assert everywhere == {("default", "default")}, everywhere


def test_sixteen_colours_give_each_log_kind_its_own_colour_never_dark_on_dark(
    tmp_path: Path,
) -> None:
    screen = console_screen(tmp_path, TERM="xterm")
    words: dict[str, str] = {}
    for kind, text in KINDS.items():
        cells = [c for c in cells_of(screen, text) if c.data.strip()]
        for c in cells:
            assert c.fg in SIXTEEN and c.bg in SIXTEEN, (kind, c)  # no 256-colour codes
            assert c.fg != c.bg, (kind, c)
            dark = {"black", "brightblack", "blue"}
            assert not (c.fg in dark and c.bg in {*dark, "default"}), (kind, c)
        words[kind] = cells[-1].fg
    assert words["error"] == "red"
    coloured = [words[k] for k in ("error", "arm", "control", "link")]
    assert len(set(coloured)) == 4, words  # an error never looks like an arming
