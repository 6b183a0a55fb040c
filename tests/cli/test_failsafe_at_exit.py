"""A failsafe left owed when a headless command ends: stderr, the final JSON, the exit code.

The pre-flight's closing STOP on a board the safety pilot holds (MANUAL) is refused:
the board may still drive what it was told, so the run does not pass, whatever its
steps did.
"""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import pytest
from waiting import DEADLINE

OWED = "FAILSAFE OWED: servo 1, 2, 3, 4 refused by the safety pilot (0xFE)"


@pytest.mark.pty
def test_a_run_that_passes_but_leaves_the_failsafe_owed_exits_1(
    pty_board_with: Callable[..., str], tmp_path: Path
) -> None:
    board = pty_board_with("--mode", "manual", "--rc", "40,200,150,90")
    run = subprocess.run(
        [sys.executable, "-m", "fap_console.cli", "preflight", "--steps", "link", "--json",
         "--port", board, "--report", str(tmp_path / "reports")],
        stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert run.returncode == 1, run.stderr
    final = json.loads(run.stdout.splitlines()[-1])
    assert final["result"] == "PASS"  # the step passed; the run does not
    assert final["ok"] is False and final["error"] == f"{OWED} at exit"
    assert final["failsafe"] == {
        "line": "STOP: failsafe refused by the safety pilot (0xFE): "
        "the servos are where the safety pilot put them",
        "owed": True,
        "servos": [1, 2, 3, 4],
        "why": OWED,
    }
    assert f"fap-console: {OWED} at exit" in run.stderr.splitlines()


def test_a_second_ctrl_c_is_held_until_the_closing_failsafe_is_out(board_name: str) -> None:
    """Ctrl-C ends the command; a second one while the client's closing failsafe goes out
    (a slow board: each echo comes after its timeout) is held, so the close finishes:
    every failsafe frame reaches the board and the port is closed before the first
    Ctrl-C ends the process."""
    import argparse
    import os
    import signal
    import threading

    import emulator
    from fap_console.commands.common import Output, open_client
    from fap_console.config import ConsoleConfig
    from fap_console.protocol import SetServo
    from fap_console.state import ArmState, LinkState

    url = f"fapemu://{board_name}?baud=0"
    args = argparse.Namespace(port=url, share=False, no_record=True, record=None)
    config = ConsoleConfig(boot_wait=0)
    failsafe = [SetServo(i + 1, v).encode() for i, v in enumerate(config.failsafe)]
    board = emulator.get_board(board_name)
    second = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    mark = 0
    with (
        pytest.raises(KeyboardInterrupt),
        open_client(args, config, Output(json_mode=False)) as client,
    ):
        client.arm()
        client.wait_for(lambda s: s.servos[2].acknowledged == 0, DEADLINE)
        client.set_servo(3, 200)
        client.wait_for(lambda s: s.servos[2].acknowledged == 200, DEADLINE)
        board.set_fault("latency", 0.6)
        mark = board.request_mark()
        second.start()
        raise KeyboardInterrupt  # the first Ctrl-C, in the command
    second.join()
    assert board.requests(mark)[:4] == failsafe  # the closing failsafe went out whole
    assert board.commanded == config.failsafe
    snap = client.snapshot()
    assert snap.link is LinkState.DISCONNECTED and snap.arm is ArmState.DISARMED  # closed
