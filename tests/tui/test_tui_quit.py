"""Quitting the real console while armed: once the screen is gone, it says where the failsafe went.

The log that said it is gone with the screen; the person who pressed `q` still reads one
line on the terminal ("failsafe sent to PORT before closing: confirmed by the board"),
beside the capture path.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from pty_console import arm, console_on_a_terminal, frames, quit_with_q, stop, wait

from fap_console.config import ConsoleConfig
from fap_console.protocol import ServoEcho

FAILSAFE = ConsoleConfig().failsafe


@pytest.mark.pty
def test_quitting_while_armed_prints_where_the_failsafe_went(tmp_path: Path) -> None:
    capture = tmp_path / "capture.jsonl"
    port = "fapemu://quitting?baud=0"
    term, proc = console_on_a_terminal(tmp_path, port, capture)
    try:
        arm(term)
        wait(lambda: ServoEcho(4, FAILSAFE[3]) in frames(capture, "rx"), "the arming failsafe")
        mark = quit_with_q(term, proc)
    finally:
        stop(proc, term)
    after = term.output(mark).split(b"\x1b[?1049l")[-1].decode(errors="replace")
    # The port as the log names it, without its options.
    assert "failsafe sent to fapemu://quitting before closing: confirmed by the board" in after
    assert f"capture: {capture}" in after


@pytest.mark.pty
def test_quitting_while_disarmed_prints_no_failsafe_line(tmp_path: Path) -> None:
    capture = tmp_path / "capture.jsonl"
    term, proc = console_on_a_terminal(tmp_path, "fapemu://?baud=0", capture)
    try:
        wait(lambda: b"CONNECTED" in term.output(), "CONNECTED on the screen")
        mark = quit_with_q(term, proc)
    finally:
        stop(proc, term)
    assert b"failsafe" not in term.output(mark).split(b"\x1b[?1049l")[-1]
