"""Signals and a lost terminal end the real console like `q`: failsafe on the wire, then exit.

The console runs in a subprocess on a pseudo-terminal of its own (as over SSH), on
an unpaced emulated board, recording a capture file: what it sent and what the
board echoed are read back from that file. SIGTERM, SIGHUP and SIGINT are honoured
with the terminal alive (it is restored), gone, or alive but unread (the console's
writes block: a stalled SSH client); a terminal that hangs up is a SIGHUP (129).
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest
from pty_console import (
    DEADLINE,
    PtyBoard,
    Terminal,
    arm,
    block_output,
    frames,
    process_state,
    start_console,
    stop,
    unlock_throttle,
    wait,
)
from pty_screen import Screen

from fap_console.config import ConsoleConfig
from fap_console.protocol import ServoEcho, SetServo

CONSOLE = """
import sys
from fap_console.tui.app import create_app
app = create_app(sys.argv[2] if len(sys.argv) > 2 else "fapemu://signalled?baud=0",
                 record=sys.argv[1])
app.run()
sys.exit(app.return_code)
"""


FAILSAFE = ConsoleConfig().failsafe
FAILSAFE_FRAMES = [SetServo(n, v) for n, v in enumerate(FAILSAFE, start=1)]
THROTTLE_UP = ServoEcho(3, 128)


def armed_console(
    tmp_path: Path, term: Terminal, *port: str
) -> tuple[subprocess.Popen[bytes], Path]:
    """The console armed, with the throttle moved from its failsafe 0 to the centre."""
    capture = tmp_path / "capture.jsonl"
    term.start()
    proc = start_console(term, ["-c", CONSOLE, str(capture), *port], tmp_path)
    arm(term)
    wait(lambda: ServoEcho(4, FAILSAFE[3]) in frames(capture, "rx"), "the arming failsafe")
    unlock_throttle(term)
    # Plain keys, not an arrow: an escape sequence split by a slow machine is a
    # lone escape and two letters.
    os.write(term.master, b"3c")
    wait(lambda: THROTTLE_UP in frames(capture, "rx"), "the throttle moved")
    return proc, capture


def failsafe_after(capture: Path, sent_before: int) -> None:
    """The failsafe went out after `sent_before` frames, and the board echoed it last."""
    sent = [f for f in frames(capture, "tx")[sent_before:] if isinstance(f, SetServo)]
    # A frame whose echo came after its deadline (a loaded machine) is sent again before
    # the next servo's: owed until echoed. Nothing else may go out, and in servo order.
    once = [f for i, f in enumerate(sent) if i == 0 or f != sent[i - 1]]
    assert once == FAILSAFE_FRAMES, sent
    assert frames(capture, "rx")[-4:] == [ServoEcho(n, v) for n, v in enumerate(FAILSAFE, 1)]


SIGNALS = [signal.SIGTERM, signal.SIGHUP, signal.SIGINT]


@pytest.mark.pty
@pytest.mark.parametrize(
    ("number", "hang_up"),
    [(s, False) for s in SIGNALS] + [(signal.SIGHUP, True)],
    ids=["SIGTERM", "SIGHUP", "SIGINT", "SIGHUP-terminal-gone"],
)
def test_a_signal_while_armed_sends_failsafe_and_restores_the_terminal(
    tmp_path: Path, number: signal.Signals, hang_up: bool
) -> None:
    """`hang_up`: the terminal closes first, as when an SSH link drops."""
    term = Terminal()
    proc, capture = armed_console(tmp_path, term)
    try:
        sent_before = len(frames(capture, "tx"))
        mark = term.mark()
        if hang_up:
            term.hang_up()
        proc.send_signal(number)
        assert proc.wait(DEADLINE) == 128 + number
    finally:
        stop(proc, term)
    failsafe_after(capture, sent_before)
    if hang_up:
        return
    restored = term.output(mark)
    assert b"\x1b[?1049l" in restored, "still in the alternate screen"
    assert b"\x1b[?1000l" in restored, "mouse reporting left on"
    assert b"\x1b[?25h" in restored, "cursor left hidden"


@pytest.mark.pty
@pytest.mark.parametrize("number", SIGNALS, ids=[s.name for s in SIGNALS])
def test_a_signal_ends_the_console_while_its_terminal_is_not_read(
    tmp_path: Path, number: signal.Signals
) -> None:
    term = Terminal()
    proc, capture = armed_console(tmp_path, term)
    try:
        block_output(proc, term)
        sent_before = len(frames(capture, "tx"))
        proc.send_signal(number)
        wait(
            lambda: (
                frames(capture, "rx")[-4:] == [ServoEcho(n, v) for n, v in enumerate(FAILSAFE, 1)]
            ),
            "the failsafe echoed",
        )
        # It ends by itself, its screen writes still blocked: the signal's own exit code.
        assert proc.wait(DEADLINE) == 128 + number
    finally:
        stop(proc, term)
    failsafe_after(capture, sent_before)


@pytest.mark.pty
def test_a_suspend_while_armed_is_a_stop_before_the_console_stops(tmp_path: Path) -> None:
    """SIGTSTP (`kill -TSTP`, a job-control shell) while ARMED: a stopped console reads no
    STOP key, so the failsafe goes out, and is echoed, before it stops; SIGCONT brings it
    back DISARMED, the log saying why."""
    term = Terminal()
    proc, capture = armed_console(tmp_path, term)
    try:
        sent_before = len(frames(capture, "tx"))
        proc.send_signal(signal.SIGTSTP)
        wait(lambda: process_state(proc) == "T", "the console stopped")
        stopped = time.time()
        mark = term.mark()
        proc.send_signal(signal.SIGCONT)
        wait(lambda: term.seen(b"CONNECTED", mark), "the console drawn again")
        # What the board got and answered before the process stopped: the failsafe, whole.
        sent = [f for f in frames(capture, "tx", stopped)[sent_before:] if isinstance(f, SetServo)]
        assert [f for i, f in enumerate(sent) if i == 0 or f != sent[i - 1]] == FAILSAFE_FRAMES
        # Polls may be answered after the failsafe's echoes (the console goes on reading the
        # board until it stops); no servo write is: the last four echoes are the failsafe's.
        echoes = [f for f in frames(capture, "rx", stopped) if isinstance(f, ServoEcho)]
        assert echoes[-4:] == [ServoEcho(n, v) for n, v in enumerate(FAILSAFE, 1)]
        screen = Screen(term)
        wait(lambda: "resumed" in screen.text(), "the log's line on the resume")
        log = screen.text()
        assert "DISARMED (STOP" in log
        assert log.index("STOP before the console stops") < log.index("stopped by SIGTSTP")
        os.write(term.master, b"q")
        assert proc.wait(DEADLINE) == 0
    finally:
        stop(proc, term)


@pytest.mark.pty
@pytest.mark.parametrize("blocked", [False, True], ids=["terminal-read", "terminal-unread"])
def test_the_terminal_going_away_is_a_hang_up(tmp_path: Path, blocked: bool) -> None:
    """The pty's other side closes (an SSH link drops; no SIGHUP: the terminal is not
    the console's controlling one): the board gets the failsafe, the console exits 129."""
    board = PtyBoard(tmp_path / "board")
    term = Terminal()
    try:
        proc, capture = armed_console(tmp_path, term, str(board.path))
        try:
            wait(lambda: board.commanded()[2] == 128, "the board holding the throttle at 128")
            if blocked:
                block_output(proc, term)
            term.hang_up()
            code = proc.wait(DEADLINE)
        finally:
            stop(proc, term)
        assert board.commanded() == FAILSAFE
    finally:
        board.close()
    assert code == 129
