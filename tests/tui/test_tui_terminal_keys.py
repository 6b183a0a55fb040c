"""Keys on a real terminal as an SSH link delivers them: an arrow split over two reads, a
lone escape (the Escape key once ESCDELAY passed), a bracketed paste, STOP; and the keys
read again after the console was stopped (SIGTSTP) and resumed (SIGCONT). textual's
driver does this reading; these hold it to what the console's keys depend on (they held
for an event-loop reader tried in its place: docs/benchmarks.md, issue 19)."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path

import pytest
from pty_console import Terminal, frames, process_state, start_console, stop, wait
from pty_screen import Screen

from fap_console.protocol import SetServo

CONSOLE = """
import sys
from fap_console.tui.app import create_app
app = create_app(None, record=sys.argv[1], spark_hz=0)
app.run()
"""


@pytest.mark.pty
def test_split_keys_a_lone_escape_a_paste_and_stop_on_a_real_terminal(tmp_path: Path) -> None:
    capture = tmp_path / "capture.jsonl"
    term = Terminal(24, 80)
    term.start()
    proc = start_console(term, ["-c", CONSOLE, str(capture)], tmp_path)
    text = Screen(term).text

    def sent(value: int) -> bool:
        return SetServo(1, value) in frames(capture, "tx")

    def shown(what: str, condition: object) -> None:
        try:
            wait(condition, what)  # type: ignore[arg-type]
        except AssertionError as error:
            raise AssertionError(f"{error}; the screen:\n{text()}") from None

    try:
        shown("CONNECTED", lambda: "CONNECTED" in text())
        os.write(term.master, b"a")
        shown("the arm question", lambda: "Press y to arm" in text())
        os.write(term.master, b"y")
        shown("ARMED", lambda: "Servos: ARMED" in text())
        # A right arrow in two reads (an SSH link splits a burst anywhere): one key.
        os.write(term.master, b"\x1b[")
        time.sleep(0.02)  # the stimulus: the rest comes later, well inside ESCDELAY
        os.write(term.master, b"C")
        shown("servo 1 = 129 on the wire", lambda: sent(129))
        # A lone escape is the Escape key once ESCDELAY passed: it cancels the entry.
        os.write(term.master, b"=")
        shown("the exact-value entry", lambda: "exact value" in text())
        os.write(term.master, b"\x1b")
        shown("the entry cancelled by escape alone", lambda: "exact value" not in text())
        # A bracketed paste into the entry is its text, whole.
        os.write(term.master, b"=")
        shown("the exact-value entry again", lambda: "exact value" in text())
        os.write(term.master, b"\x1b[200~99\x1b[201~")
        os.write(term.master, b"\r")
        shown("servo 1 = 99 on the wire, pasted", lambda: sent(99))
        os.write(term.master, b" ")
        shown("DISARMED after STOP", lambda: "DISARMED (STOP" in text())
        os.write(term.master, b"q")
        assert proc.wait(20) == 0
    finally:
        stop(proc, term)


@pytest.mark.pty
def test_keys_reach_the_console_after_a_suspend_and_resume(tmp_path: Path) -> None:
    """SIGTSTP stops the console (textual leaves application mode, the reading stops);
    SIGCONT brings it back, reading its terminal again."""
    term = Terminal(24, 80)
    term.start()
    proc = start_console(term, ["-c", CONSOLE, str(tmp_path / "capture.jsonl")], tmp_path)
    try:
        wait(lambda: term.seen(b"CONNECTED"), "CONNECTED")
        proc.send_signal(signal.SIGTSTP)
        wait(lambda: process_state(proc) == "T", "the console stopped")
        mark = term.mark()
        proc.send_signal(signal.SIGCONT)
        wait(lambda: process_state(proc) != "T", "the console running again")
        wait(lambda: term.seen(b"CONNECTED", mark), "the screen drawn again")
        mark = term.mark()
        os.write(term.master, b"a")
        wait(lambda: term.seen(b"Press y to arm", mark), "the arm question, asked by a key")
        os.write(term.master, b"\x1b")  # a lone escape: no
        wait(lambda: term.seen(b"arming cancelled", mark), "the question answered by escape")
        os.write(term.master, b"q")
        assert proc.wait(20) == 0
    finally:
        stop(proc, term)
