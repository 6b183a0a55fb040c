"""The dead-man STOPs at its deadline even while the console's UI cannot run (issue 15, item 5).

A stalled SSH client: the terminal stays open and nobody reads it, so the console's
writes fill the pty, its writer blocks, and its event loop with it. The dead-man
ticks on the client's link thread, not on that loop: the board still gets the
failsafe at the deadline, with not one byte drawn meanwhile.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from pty_console import Terminal, arm, block_output, console_on_a_terminal, stop, unlock_throttle
from pty_screen import Board, Screen, until

from fap_console.config import ConsoleConfig

FAILSAFE = ConsoleConfig().failsafe
DEADMAN = 6.0
"""Seconds: long enough to block the UI well before it (the countdown shows all along)."""


def keep_repainting(proc: subprocess.Popen[bytes], term: Terminal, seconds: float) -> None:
    """More full repaints than textual's writer queue holds (30): with the pty full, the
    writer is stuck, the queue fills, and the event loop blocks on the next write."""
    end = time.monotonic() + seconds
    size = 0
    while time.monotonic() < end:
        size += 1
        term.resize(24 + size % 2, 80 + size % 7)
        proc.send_signal(signal.SIGWINCH)
        time.sleep(0.05)  # a repaint per 50 ms, 40 in all


@pytest.mark.pty
def test_the_dead_man_stops_with_the_terminal_unread(tmp_path: Path) -> None:
    board = Board(tmp_path / "board", "--baud", "0")
    term, proc = console_on_a_terminal(
        tmp_path, str(board.path), tmp_path / "capture.jsonl", "--deadman", str(DEADMAN)
    )
    screen = Screen(term)
    try:
        arm(term)
        until(lambda: board.commanded() == FAILSAFE, "the arming failsafe")
        unlock_throttle(term)
        os.write(term.master, b"3c")  # the throttle up to 128: the last key
        until(lambda: board.commanded()[2] == 128, "the throttle held at 128")
        block_output(proc, term)
        keep_repainting(proc, term, 2.0)
        unread = term.unread()
        assert board.commanded()[2] == 128, "the dead-man fired before the UI blocked"
        # No key, and the UI stuck in a write: only the link thread can still act.
        until(lambda: board.commanded() == FAILSAFE, "the dead-man's failsafe on the board")
        assert term.unread() == unread, "the console drew something: its UI was not blocked"
        # Read again: the screen says what happened.
        term.resize(24, 80)
        term.start_reading()
        proc.send_signal(signal.SIGWINCH)  # a full repaint at 80x24
        screen.wait_for(" DISARMED ", "dead-man: no key for")
    finally:
        stop(proc, term)
        board.close()
