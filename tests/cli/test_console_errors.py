"""Runtime failures: one line on stderr, exit 1 (130 interrupted), a traceback only with --debug."""

from __future__ import annotations

import json
import os
import re
import signal
import threading
from pathlib import Path

import pytest
from board_watch import requests_served, wait_for_requests
from processes import console, run_console, signal_after_lines

from emulator import forget_board, get_board

FAST = "fapemu://?baud=0"


@pytest.mark.parametrize(
    ("port", "words"),
    [
        ("/dev/ttyFAP-does-not-exist", "no such port /dev/ttyFAP-does-not-exist"),
    ],
)
@pytest.mark.parametrize("command", [["send", "1", "2"], ["read"], ["check"]])
def test_a_port_that_cannot_be_opened_is_one_line_exit_1(
    cli, port: str, words: str, command: list[str]
) -> None:
    run = cli(command[0], "--port", port, "--no-record", *command[1:])
    assert run.code == 1
    assert run.out == ""
    assert words in run.error_line()


def test_a_silent_board_is_reported_within_a_second(cli) -> None:
    run = cli("send", "--boot-wait", "0", "--port", "fapemu://?drop=all", "--no-record", "1", "2")
    assert run.code == 1
    # One request's timeout (from the baud), said in the line; not a retry loop.
    found = re.search(r"no answer to servo 1 = 2 within (\d+) ms", run.error_line())
    assert found and int(found[1]) < 1000, run.error_line()


@pytest.mark.parametrize("fault", ["drop=all", "corrupt=1"])
@pytest.mark.parametrize(
    "command", [["send", "--yes", "3", "200"], ["fast-write", "--yes", "1", "2", "3"]]
)
def test_a_write_without_its_echo_says_it_may_still_have_taken_effect(
    cli, fault: str, command: list[str]
) -> None:
    url = f"fapemu://?baud=0&{fault}"
    run = cli(command[0], "--boot-wait", "0", "--port", url, "--no-record", *command[1:])
    assert run.code == 1
    line = run.error_line()
    # The board may have obeyed and only the echo been lost or garbled: say so,
    # and say how to find out.
    assert "no answer" in line or "checksum" in line, line
    assert line.endswith(
        f"it may still have taken effect: check with: fap-console read --port '{url}'"
    )
    assert line.count("effect") == 1  # said once, whatever the client's own text says


def test_an_unwritable_capture_file_is_one_line_and_the_board_is_still_read(
    cli, tmp_path: Path
) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    run = cli("read", "--port", FAST, "--record", str(blocker / "capture.jsonl"))
    assert run.code == 0  # the exit code is about the board; the capture is said on stderr
    assert "capture off: cannot create capture file" in run.error_line()
    assert "rudder    0      20.0°" in run.out


def test_debug_adds_the_traceback(cli) -> None:
    run = cli("read", "--port", "/dev/ttyFAP-does-not-exist", "--no-record", "--debug")
    assert run.code == 1
    assert "Traceback" in run.err
    assert run.err.splitlines()[-1].startswith("fap-console: no such port")


@pytest.mark.parametrize(
    ("sig", "code", "message"),
    [
        (signal.SIGINT, 130, "fap-console: interrupted\n"),
        (signal.SIGTERM, 143, "fap-console: stopped by SIGTERM\n"),
    ],
)
def test_a_long_sweep_stopped_by_a_signal_exits_cleanly(
    tmp_path: Path, sig: signal.Signals, code: int, message: str
) -> None:
    capture = tmp_path / "c.jsonl"
    proc = console(
        "sweep", "--port", "fapemu://", "--record", str(capture), "--servo", "1", "--repeat", "50"
    )
    out, err = signal_after_lines(proc, capture, 10, sig)
    assert proc.returncode == code
    assert err.splitlines()[1:] == message.splitlines()  # line 0 is the capture path
    assert "Traceback" not in err


def test_the_real_entry_point_runs_a_command() -> None:
    proc = run_console("read", "--port", FAST, "--no-record", "--json")
    assert (proc.returncode, proc.stderr) == (0, "")
    assert json.loads(proc.stdout)["values"] == [0, 0, 0, 0]


def test_a_board_unplugged_mid_sweep_fails_the_run_in_one_line(cli) -> None:
    name = f"cli-unplug-{os.getpid()}"
    board = get_board(name)
    unplugged = threading.Event()
    served: list[int] = []

    def pull_the_cable() -> None:
        wait_for_requests(board, 20, 20)
        board.unplug()
        served.append(requests_served(board))  # unplugged: no more come
        unplugged.set()

    puller = threading.Thread(target=pull_the_cable, daemon=True)
    puller.start()
    try:
        run = cli("sweep", "--port", f"fapemu://{name}", "--no-record", "--servo", "1")
        puller.join(20)
        assert unplugged.is_set()
        assert run.code == 1
        line = run.error_line()
        found = re.fullmatch(
            rf"fap-console: board disconnected after (\d+) of 767 frames verified: "
            rf"fapemu://{name} \(.+\)",
            line,
        )
        assert found, line
        verified = int(found.group(1))
        # Verified: echoed and read before the cable went, so at most what the board
        # served by then; at least one, since the window holds at most 10 frames and
        # the board served 20 requests. (How many of its echoes the sweep had read
        # when the cable went is the machine's speed: 14 under load once.)
        assert 1 <= verified <= served[0]
        # The partial summary, then the failsafe that could not reach the board.
        assert f"verified {verified}/767 frames in " in run.out
        assert "failsafe NOT confirmed: servo 1 (rudder) to 128" in run.out
    finally:
        forget_board(name)


def test_an_interrupted_sweep_prints_a_partial_summary(tmp_path: Path) -> None:
    capture = tmp_path / "c.jsonl"
    proc = console(
        "sweep", "--port", "fapemu://", "--record", str(capture), "--servo", "1", "--repeat", "50"
    )
    out, err = signal_after_lines(proc, capture, 20, signal.SIGINT)
    assert proc.returncode == 130
    found = re.search(r"^verified (\d+)/(\d+) frames in [\d.]+ s: ", out, re.MULTILINE)
    assert found, out
    assert 0 < int(found.group(1)) < int(found.group(2))
    assert "\nround trip: " in out and "\nerrors: " in out
