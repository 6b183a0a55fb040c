"""End to end: the console as a subprocess on a real pseudo-terminal, its output read by
a VT emulator (pyte), over a busy run: arm, moves, the safety pilot's switch both ways,
the traffic pane, STOP, polling off. At the end the terminal must equal a forced full
repaint (a resize by a column and back), cell for cell (issue 8)."""

from __future__ import annotations

import contextlib
import signal
import time
from collections.abc import Callable
from pathlib import Path

import pyte
from pty_console import DEADLINE, Terminal, start_console, stop, wait
from pty_screen import Screen

QUIET = 1.5
"""Seconds without output that count as a still screen (the status line repaints its
round trip and wire share at most once a second)."""
WIDTH, HEIGHT = 80, 24

CONSOLE = """
from fap_console.tui.app import create_app
# Sparklines sampled never: a sample each second would move the screen during the check.
app = create_app(None, record=False, spark_hz=0)
app.run()
"""


def emulate(data: bytes, width: int = WIDTH, height: int = HEIGHT) -> pyte.Screen:
    screen = pyte.Screen(width, height)
    pyte.ByteStream(screen).feed(data)
    return screen


def grid(screen: pyte.Screen) -> list[list[object]]:
    return [[screen.buffer[y][x] for x in range(screen.columns)] for y in range(screen.lines)]


def test_the_terminal_equals_a_full_repaint_after_a_busy_run(tmp_path: Path) -> None:
    term = Terminal(HEIGHT, WIDTH)
    term.start()
    proc = start_console(term, ["-c", CONSOLE], tmp_path, unset=["NO_COLOR"], COLORTERM="truecolor")

    screen_text = Screen(term, WIDTH, HEIGHT).text

    def shows(text: str) -> Callable[[], bool]:
        return lambda: text in screen_text()

    def see(text: str) -> None:
        """Wait for `text` on the screen; a timeout shows the screen (a rare one under load
        waiting for SAFETY PILOT gave no clue)."""
        try:
            wait(shows(text), text)
        except AssertionError as error:
            raise AssertionError(f"{error}; the screen:\n{screen_text()}") from None

    try:
        wait(shows(" CONNECTED "), "CONNECTED")
        term.press(b"a")
        wait(shows("Press y to arm"), "the arm question")
        term.press(b"y")
        wait(shows("Servos: ARMED"), "ARMED")

        def enter(servo: int, value: int) -> None:
            """Select `servo` and type an exact value into its dialog."""
            term.press(str(servo).encode())
            time.sleep(0.05)  # the selection is its own repaint, as a typist's is
            term.press(b"=")
            wait(shows(": exact value"), "the value entry")
            term.press(f"{value}\r".encode())
            try:
                wait(lambda: ": exact value" not in screen_text(), "the value entry closed")
            except AssertionError as error:
                raise AssertionError(f"{error}; the screen:\n{screen_text()}") from None

        # Plain keys (an arrow's escape sequence can arrive split on a slow machine).
        enter(1, 40)
        enter(3, 200)
        term.press(b"t")  # the traffic pane: the log narrows, its lines wrap again
        enter(2, 7)
        term.press(b"f")  # fast write: servos 1-3 in one frame
        enter(1, 250)
        term.press(b"f")
        term.press(b"m")  # the safety pilot takes over: shown once a servo command answers
        enter(4, 99)
        see("SAFETY PILOT")
        enter(2, 128)
        time.sleep(1.0)  # the safety pilot's sticks move the read-backs meanwhile
        term.press(b"m")
        enter(1, 128)
        try:
            wait(lambda: "SAFETY PILOT" not in screen_text().split("\n")[0], "AUTOPILOT again")
        except AssertionError as error:
            raise AssertionError(f"{error}; the screen:\n{screen_text()}") from None
        term.press(b"t")
        term.press(b" ")
        see("DISARMED")
        term.press(b"p")
        see("poll off")
        # With no polls the control word goes stale 2 s after the last answer: the last
        # change the screen makes by itself, waited for before the screen is still.
        wait(shows("control last seen"), "the control word stale")
        wait(lambda: term.quiet_for() > QUIET, "a still screen", timeout=30.0)

        before = grid(emulate(term.output()))
        # Forced full repaint: a column narrower, and back. A repaint covers every cell, so
        # what it draws on a blank screen is complete once it is all written: waited for
        # until it shows what the terminal did (a loaded machine writes it in pieces, with
        # pauses between), and compared cell by cell below if it never does.
        for width in (WIDTH - 1, WIDTH):
            mark = term.mark()
            term.resize(HEIGHT, width)
            proc.send_signal(signal.SIGWINCH)
            wait(lambda m=mark: term.output(m), f"a repaint at {width} columns")
        with contextlib.suppress(AssertionError):
            wait(lambda: grid(emulate(term.output(mark))) == before, "the full repaint")
        after = emulate(term.output(mark))
        assert proc.poll() is None, "the console died"
        term.press(b"q")
        assert proc.wait(DEADLINE) == 0
    finally:
        stop(proc, term)

    repainted = grid(after)
    diff = [
        f"row {y:2}: terminal {''.join(c.data for c in a)!r}\n"
        f"        repainted {''.join(c.data for c in b)!r}"
        for y, (a, b) in enumerate(zip(before, repainted, strict=True))
        if a != b
    ]
    assert not diff, "the terminal showed what a full repaint does not:\n" + "\n".join(diff)
