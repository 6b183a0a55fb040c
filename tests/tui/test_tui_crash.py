"""A bug in the UI while armed ends the console at the failsafe: exit 70, crash file, one line.

The faults are injected where textual catches them: a widget whose render raises
and an action that raises. The emulated board shows what reached it.
"""

from __future__ import annotations

import asyncio
import os
import re
import signal
import time
from pathlib import Path
from typing import Any

import pytest
from pty_console import Terminal, arm, frames, start_console, stop, unlock_throttle, wait
from textual.pilot import Pilot
from tui_support import DEADLINE, FAST, armed, board_of, drive, fast_app, say_yes, until

from fap_console.config import ConsoleConfig
from fap_console.link.crash import CRASH_EXIT
from fap_console.protocol import ServoEcho
from fap_console.tui.app import ConsoleApp
from fap_console.tui.screens.confirm import UnlockConfirm
from fap_console.tui.widgets.status import StatusLine

FAILSAFE = ConsoleConfig().failsafe


class Injected(RuntimeError):
    """The bug a test puts into the console."""


def _boom(*_: object) -> Any:
    raise Injected("injected UI bug")


def _crash_files(state: Path) -> list[Path]:
    return sorted((state / "fap-console" / "crashes").glob("*console*.txt"))


async def _throttle_up(pilot: Pilot[Any]) -> None:
    app = pilot.app
    assert isinstance(app, ConsoleApp)
    await armed(pilot)
    await say_yes(pilot, UnlockConfirm, "u")
    await pilot.press("3", "c")  # the throttle unlocked, from its failsafe 0 up
    board = board_of(app)
    await until(pilot, lambda: board.commanded[2] == 128, "the board holding the throttle up")


@pytest.mark.parametrize("where", ["render", "action"])
def test_a_ui_bug_while_armed_sends_the_failsafe_and_exits_70(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, where: str
) -> None:
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path))
    name = f"crash-{where}-{os.getpid()}"
    app = fast_app(f"fapemu://{name}?{FAST}")
    board = board_of(app)

    async def scenario(pilot: Pilot[Any]) -> None:
        await _throttle_up(pilot)
        if where == "render":
            status = app.query_one(StatusLine)
            monkeypatch.setattr(status, "render", _boom)
            status.refresh()
        else:
            monkeypatch.setattr(ConsoleApp, "action_read_once", _boom)
            await pilot.press("r")
        # Not pilot.pause: it repaints the screen in the test's own task, so the
        # render's exception would come here instead of where the app catches it.
        deadline = time.monotonic() + DEADLINE
        while app.return_code is None:
            assert time.monotonic() < deadline, "the app never ended"
            await asyncio.sleep(0.01)

    with pytest.raises(Injected):  # run_test hands the bug to the test, as textual does
        drive(app, scenario)
    assert tuple(board.commanded) == FAILSAFE
    assert app.return_code == CRASH_EXIT
    files = _crash_files(tmp_path)
    assert len(files) == 1
    assert "Injected: injected UI bug" in files[0].read_text()
    assert app.crash_message == (
        f"fap-console: internal error in the console: failsafe sent to fapemu://{name} "
        f"before closing: confirmed by the board; details in {files[0]}"
    )


CRASHING = """
import sys
from fap_console import cli
from fap_console.tui.app import ConsoleApp
from fap_console.tui.widgets.status import StatusLine
from fap_console.tui.screens.confirm import UnlockConfirm

def raiser(*_):
    raise RuntimeError("injected UI bug")

def boom(self):
    if WHERE == "action":
        raiser()
    status = self.query_one(StatusLine)  # its next render raises, in textual's own loop
    status.render = raiser
    status.refresh()

WHERE = sys.argv.pop(1)
ConsoleApp.action_read_once = boom
sys.exit(cli.main(sys.argv[1:]))
"""


@pytest.mark.pty
@pytest.mark.parametrize("where", ["render", "action"])
def test_the_real_console_exits_70_with_one_line_naming_the_crash_file(
    tmp_path: Path, where: str
) -> None:
    capture = tmp_path / "capture.jsonl"
    term = Terminal()
    term.start()
    argv = ["-c", CRASHING, where, "--port", "fapemu://?baud=0", "--record", str(capture)]
    proc = start_console(term, argv, tmp_path)
    try:
        arm(term)
        wait(lambda: ServoEcho(4, FAILSAFE[3]) in frames(capture, "rx"), "the arming failsafe")
        unlock_throttle(term)
        os.write(term.master, b"3c")
        wait(lambda: ServoEcho(3, 128) in frames(capture, "rx"), "the throttle moved")
        mark = term.mark()
        os.write(term.master, b"r")
        code = proc.wait(20)
        wait(lambda: b"capture: " in term.output(mark), "the last lines")
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
        stop(proc, term)
    assert code == CRASH_EXIT
    assert frames(capture, "rx")[-4:] == [ServoEcho(n, v) for n, v in enumerate(FAILSAFE, 1)]
    files = _crash_files(tmp_path)
    assert len(files) == 1
    after = term.output(mark)
    tail = after[after.rindex(b"\x1b[?1049l") :].decode()  # after the screen is restored
    tail = re.sub(r"\x1b\[[?>=<]?[0-9;]*[a-zA-Z]", "", tail)
    lines = [line for line in tail.split("\r\n") if line.startswith("fap-console")]
    assert lines == [
        "fap-console: internal error in the console: failsafe sent to built-in emulator "
        f"before closing: confirmed by the board; details in {files[0]}"
    ], tail
    assert "Traceback" not in tail
