"""Issue 15's three reports on the real console, over `fap-emulator --pty` at 9600 baud.

The console runs on a pseudo-terminal of its own at 80x24 (as over SSH); its screen
is read with a VT emulator, as a person reads it. The board is a process of its own
driven by its control lines: the safety pilot's switch, a pulled cable (`unplug`:
the board keeps its state), a noisy line (`fault noise`), a silent board. Each ends
with the board on the failsafe within 3 s of the hand-back (or of the noisy
reconnect), and the screen saying what is true at each step.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest
from pty_console import arm, console_on_a_terminal, quit_with_q, stop, unlock_throttle
from pty_screen import Board, Screen, until

from fap_console.config import ConsoleConfig

pytestmark = pytest.mark.pty

FAILSAFE = ConsoleConfig().failsafe
STICKS = "40,200,150,90"
"""The safety pilot's sticks, away from every failsafe value."""
OWED_REFUSED = "FAILSAFE OWED: servo 1, 2, 3, 4 refused by the safety pilot (0xFE)"
THROTTLE_OWED = "FAILSAFE OWED: servo 3 refused by the safety pilot (0xFE)"


def throttle_at_192(term_screen: Screen, board: Board) -> None:
    """Armed, the throttle (servo 3) unlocked, typed to 192 and held by the board."""
    arm(term_screen.term)
    until(lambda: board.commanded() == FAILSAFE, "the arming failsafe on the board")
    unlock_throttle(term_screen.term)  # the throttle's own yes, once armed
    os.write(term_screen.term.master, b"3=")
    term_screen.wait_for("Servo 3")
    os.write(term_screen.term.master, b"192\r")
    until(lambda: board.commanded()[2] == 192, "the board holding the throttle at 192")
    term_screen.wait_for(" CONNECTED ", " AUTOPILOT ", " ARMED ")


def test_report_1_a_refused_failsafe_stays_owed_until_the_hand_back(tmp_path: Path) -> None:
    board = Board(tmp_path / "board", "--rc", STICKS)
    term, proc = console_on_a_terminal(tmp_path, str(board.path), tmp_path / "capture.jsonl")
    screen = Screen(term)
    try:
        throttle_at_192(screen, board)
        assert board.control("unplug 3s") == "unplugged for 3 s"
        # The cable is out: nothing can go, the throttle may still be up, and it says so.
        screen.wait_for(" DISCONNECTED ", " UNKNOWN ", " DISARMED ")
        screen.wait_for("FAILSAFE OWED: servo 1, 2, 3, 4 not sent yet")
        assert board.control("mode manual") == "mode manual"  # the pilot takes over meanwhile
        assert board.commanded()[2] == 192
        # Back: refused, and still owed; the pilot's sticks drive the servos.
        screen.wait_for(" CONNECTED ", " SAFETY PILOT ", " DISARMED ", OWED_REFUSED)
        assert board.outputs() == tuple(int(v) for v in STICKS.split(","))
        sent = board.requests()
        until(lambda: board.requests() > sent + 8, "the failsafe going again at the probe rate")
        assert board.commanded()[2] == 192 and screen.shows(OWED_REFUSED)
        # The hand-back: the first command the board takes is the failsafe.
        assert board.control("mode auto") == "mode auto"
        handed_back = time.monotonic()
        on_failsafe = until(lambda: board.outputs() == FAILSAFE, "the failsafe on the board")
        assert on_failsafe - handed_back < 3.0
        screen.wait_for(" CONNECTED ", " AUTOPILOT ", " DISARMED ", "confirmed by the board")
        until(lambda: not screen.shows("FAILSAFE OWED"), "the debt gone from the mode bar")
        quit_with_q(term, proc)
    finally:
        stop(proc, term)
        board.close()


def test_report_2_a_noisy_reconnect_pays_nothing_until_the_echo(tmp_path: Path) -> None:
    board = Board(tmp_path / "board", "--rc", STICKS)
    term, proc = console_on_a_terminal(tmp_path, str(board.path), tmp_path / "capture.jsonl")
    screen = Screen(term)
    try:
        throttle_at_192(screen, board)
        assert board.control("unplug 2s") == "unplugged for 2 s"
        screen.wait_for(" DISCONNECTED ", "FAILSAFE OWED: servo 1, 2, 3, 4 not sent yet")
        # The first failsafe frames on the new link arrive damaged: the board answers
        # 0xFD and applies nothing.
        assert board.control("fault noise 4") == "fault noise 4"
        until(lambda: board.status()["checksum_errors"] == "4", "four damaged failsafe frames")
        noisy = time.monotonic()
        on_failsafe = until(lambda: board.commanded() == FAILSAFE, "the failsafe on the board")
        assert on_failsafe - noisy < 3.0
        screen.wait_for(
            "link back: failsafe sent, NOT confirmed by the board (checksum (0xFD) for servo",
            "failsafe sent again, confirmed by the board",
        )
        screen.wait_for(" CONNECTED ", " AUTOPILOT ", " DISARMED ")
        until(lambda: not screen.shows("FAILSAFE OWED"), "the debt gone from the mode bar")
        quit_with_q(term, proc)
    finally:
        stop(proc, term)
        board.close()


def test_report_3_a_board_that_answers_after_a_silence_is_shown_answering(
    tmp_path: Path,
) -> None:
    board = Board(tmp_path / "board", "--rc", STICKS)
    term, proc = console_on_a_terminal(tmp_path, str(board.path), tmp_path / "capture.jsonl")
    screen = Screen(term)
    try:
        throttle_at_192(screen, board)
        # The pilot takes over and the line goes quiet (the board hears, answers nothing).
        assert board.control("mode manual") == "mode manual"
        assert board.control("fault drop all") == "fault drop all"
        screen.wait_for(" NO RESPONSE ", " UNKNOWN ", " DISARMED ", "FAILSAFE OWED")
        time.sleep(3.0)  # the silence the report had: 3 s with the pilot in control
        assert board.commanded()[2] == 192  # refused while it was quiet, as in MANUAL
        assert board.control("fault drop off") == "fault drop off"
        back = time.monotonic()
        # Its answers are answers: CONNECTED, the pilot has it, and still owed.
        shown = screen.wait_for(" CONNECTED ", " SAFETY PILOT ", OWED_REFUSED)
        assert shown - back < 2.0
        assert not screen.shows("late reply")
        assert board.control("mode auto") == "mode auto"
        handed_back = time.monotonic()
        on_failsafe = until(lambda: board.outputs() == FAILSAFE, "the failsafe on the board")
        assert on_failsafe - handed_back < 3.0
        screen.wait_for(" CONNECTED ", " AUTOPILOT ", " DISARMED ", "confirmed by the board")
        until(lambda: not screen.shows("FAILSAFE OWED"), "the debt gone from the mode bar")
        quit_with_q(term, proc)
    finally:
        stop(proc, term)
        board.close()


def test_quitting_with_the_failsafe_owed_says_so_and_exits_1(tmp_path: Path) -> None:
    board = Board(tmp_path / "board", "--rc", STICKS)
    term, proc = console_on_a_terminal(tmp_path, str(board.path), tmp_path / "capture.jsonl")
    screen = Screen(term)
    try:
        throttle_at_192(screen, board)
        assert board.control("mode manual") == "mode manual"
        os.write(term.master, b" ")  # STOP: refused by the board in MANUAL
        # Servos 1, 2 and 4 hold their failsafe since the arming (echoed, nothing sent
        # since): only the throttle's is owed.
        screen.wait_for(" SAFETY PILOT ", " DISARMED ", THROTTLE_OWED)
        mark = term.mark()
        os.write(term.master, b"q")
        assert proc.wait(20) == 1
        until(lambda: b"at exit" in term.output(mark), "the line after the screen")
    finally:
        stop(proc, term)
        board.close()
    after = term.output(mark).split(b"\x1b[?1049l")[-1].decode(errors="replace")
    assert (
        f"failsafe sent to {board.path} before closing: refused by the safety pilot (0xFE)"
    ) in after
    assert f"fap-console: {THROTTLE_OWED} at exit" in after
