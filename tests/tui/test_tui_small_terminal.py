"""Small terminals, as they reach a terminal (pyte reads the real console on a pty): at 60x16
the footer keeps `? Help` and `q Quit`, the traffic pane and the log both get rows, and the
pre-flight's prompt is on the screen; below its minimum the pre-flight says the terminal is
too small."""

from __future__ import annotations

import signal
from collections.abc import Callable
from pathlib import Path

import pyte
import pytest
from pty_console import Terminal, start_console, stop, wait

pytestmark = pytest.mark.pty


class Screen:
    """The console on a pty of `cols` x `rows`, its output fed to pyte as it comes."""

    def __init__(self, tmp_path: Path, cols: int, rows: int) -> None:
        self.term = Terminal(rows, cols)
        self.term.start()
        argv = ["-m", "fap_console.cli", "--port", "fapemu://?baud=0&rc=128,128,0,128",
                "--no-record"]  # fmt: skip
        self.proc = start_console(self.term, argv, tmp_path, COLORTERM="truecolor")
        self.screen = pyte.Screen(cols, rows)
        self.stream = pyte.ByteStream(self.screen)
        self.fed = 0

    def lines(self) -> list[str]:
        data = self.term.output(self.fed)
        self.fed += len(data)
        self.stream.feed(data)
        return list(self.screen.display)

    def shows(self, text: str) -> Callable[[], bool]:
        return lambda: any(text in line for line in self.lines())

    def resize(self, cols: int, rows: int) -> None:
        self.term.resize(rows, cols)
        self.screen.resize(rows, cols)
        self.proc.send_signal(signal.SIGWINCH)

    def row_of(self, text: str) -> int:
        return next(y for y, line in enumerate(self.lines()) if text in line)


def test_at_60x16_every_key_that_matters_and_every_pane_has_room(tmp_path: Path) -> None:
    s = Screen(tmp_path, 60, 16)
    try:
        wait(s.shows(" CONNECTED "), "CONNECTED")
        wait(lambda: "q Quit" in s.lines()[-1], "the footer")
        assert "? Help" in s.lines()[-1] and "space STOP" in s.lines()[-1]
        s.term.press(b"a")
        wait(s.shows("Press y to arm"), "the arm question")
        s.term.press(b"y")
        wait(lambda: "u Unlock" in s.lines()[-1], "armed, the unlock key in the footer")
        footer = s.lines()[-1]
        for key in ("space STOP", "a Disarm", "u Unlock", "? Help", "q Quit"):
            assert key in footer, footer  # armed, a disarms: the footer says so
        s.term.press(b"t")
        wait(s.shows("─Traffic"), "the traffic pane")
        wait(s.shows(" TX "), "traffic in it")
        log, traffic = s.row_of("─Log:"), s.row_of("─Traffic")
        status = next(y for y, line in enumerate(s.lines()) if line.startswith(" RTT "))
        assert traffic - log >= 3, s.lines()  # the log: two rows at least
        assert status - traffic >= 3, s.lines()  # and the traffic too
        s.term.press(b"t")
        wait(lambda: not s.shows("─Traffic")(), "the traffic pane closed")
        wait(s.shows("Board read-back"), "the read-backs back")
    finally:
        stop(s.proc, s.term)


def test_the_pre_flight_prompt_stays_on_a_small_screen_and_too_small_says_so(
    tmp_path: Path,
) -> None:
    s = Screen(tmp_path, 60, 16)
    try:
        wait(s.shows(" CONNECTED "), "CONNECTED")
        s.term.press(b"P")
        wait(s.shows("press Enter"), "the first question")
        s.term.press(b"\r")
        wait(s.shows("switch to MANUAL now"), "the switch prompt on the screen")
        wait(s.shows("m flips the switch"), "the emulator's key for it")
        wait(s.shows(" s left"), "its countdown")
        assert "space STOP" in s.lines()[-1]
        s.resize(50, 11)  # below the pre-flight's minimum, 40x12
        wait(s.shows("terminal too small: 50x11, needs at least 40x12"), "too small")
        s.resize(60, 16)
        wait(s.shows("switch to MANUAL now"), "the prompt back")
        s.term.press(b" ")  # STOP: the check ends, back on the main screen
        wait(s.shows("Servos: LOCKED while DISARMED"), "the main screen, DISARMED")
    finally:
        stop(s.proc, s.term)
