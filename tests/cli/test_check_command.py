"""`check` on boards that misbehave: a hung board, a wrong echo, a report path that cannot work."""

from __future__ import annotations

import json
import os
import threading
import tty
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

import pytest

from emulator import forget_board, get_board

CLASS_NAMES = ("ServoEcho", "FastWriteEcho", "ReadInReply", "FastReadReply", "ErrorReply", "Echo")


@pytest.fixture
def wrong_echo_board() -> Iterator[str]:
    """A real pseudo-terminal whose "board" echoes every servo command as servo 1 = 40."""
    master, slave = os.openpty()
    tty.setraw(slave)
    path = os.ttyname(slave)
    done = threading.Event()

    def answer() -> None:
        pending = b""
        while not done.is_set():
            try:
                pending += os.read(master, 64)
            except OSError:  # the master was closed: the test is over
                return
            while pending:
                size = 5 if pending[0] in (0x05, 0x06) else 3
                if len(pending) < size:
                    break
                request, pending = pending[:size], pending[size:]
                reply = b"\x00\x28\xaa" if request[0] <= 0x03 else b"\xff\xff\xaa"
                os.write(master, reply)

    thread = threading.Thread(target=answer, daemon=True)
    thread.start()
    try:
        yield path
    finally:
        done.set()
        os.close(slave)
        os.close(master)
        thread.join(5)


def test_a_hung_board_stops_check_after_two_timeouts(cli, tmp_path: Path) -> None:
    junit = tmp_path / "report.xml"
    run = cli(
        "check",
        "--boot-wait",
        "0",
        "--port",
        "fapemu://?drop=all",
        "--no-record",
        "--junit",
        str(junit),
    )
    assert run.code == 1
    assert run.error_line() == (
        "fap-console: board not answering: 11 checks not run "
        "(2 timeouts in a row; is it powered and on this port?)"
    )
    assert "13 checks: 0 passed, 2 failed, 11 not run" in run.out
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite is not None
    assert (suite.get("tests"), suite.get("failures"), suite.get("skipped")) == ("13", "2", "11")
    assert len([c for c in suite.findall("testcase") if c.find("skipped") is not None]) == 11


def test_a_hung_board_in_json(cli) -> None:
    run = cli("check", "--boot-wait", "0", "--port", "fapemu://?drop=all", "--no-record", "--json")
    records = [json.loads(line) for line in run.out.splitlines()]
    assert [r["ran"] for r in records[:-1]] == [True, True] + [False] * 11
    assert (records[-1]["not_run"], records[-1]["failed"], records[-1]["ok"]) == (11, 2, False)


@pytest.mark.parametrize(
    ("junit", "problem"),
    [
        # A missing folder is made (tests/cli/test_usage_rules.py); a file in its way is not.
        ("notes.txt/report.xml", "a file is in the way of a folder on its path"),
        (".", "it is a directory"),
    ],
)
def test_an_unusable_junit_path_fails_before_the_board_is_touched(
    cli, tmp_path: Path, junit: str, problem: str
) -> None:
    name = f"check-junit-{tmp_path.name}"
    board = get_board(name)
    try:
        (tmp_path / "notes.txt").write_text("a file\n")
        target = tmp_path / junit
        run = cli("check", "--port", f"fapemu://{name}?baud=0", "--no-record", "--junit",
                  str(target))  # fmt: skip
        assert run.code == 1
        assert run.out == ""
        line = run.error_line()
        assert line.startswith(f"fap-console: cannot write the JUnit report {target}: {problem}")
        assert board.status()["counters"]["requests"] == 0
    finally:
        forget_board(name)


@pytest.mark.pty
def test_check_says_which_servo_echoed_and_never_a_class_name(cli, wrong_echo_board) -> None:
    run = cli("check", "--port", wrong_echo_board, "--no-record", "--json")
    assert run.code == 1
    rows = {r["check"]: r for r in map(json.loads, run.out.splitlines()[:-1])}
    assert rows["set servo 2 (elevator)"]["got"] == "echo of servo 1 = 40 (00 28 AA)"
    assert rows["set servo 2 (elevator)"]["expected"] == "echo of servo 2 = 128 or 0xFE"
    for name in CLASS_NAMES:
        assert name not in run.out and name not in run.err


@pytest.mark.pty
def test_send_and_sweep_describe_a_wrong_echo_in_words(cli, wrong_echo_board) -> None:
    send = cli("send", "--port", wrong_echo_board, "--no-record", "2", "9")
    assert send.error_line() == (
        "fap-console: set servo 2 (elevator) to 9 (22.1°): "
        "sent servo 2 = 9 (01 09 AA), got echo of servo 1 = 40 (00 28 AA)"
    )
    sweep = cli("sweep", "--port", wrong_echo_board, "--no-record", "--json", "--servo", "2",
                "--step", "128")  # fmt: skip
    assert sweep.code == 1
    failures = [json.loads(line) for line in sweep.out.splitlines()[:-1]]
    assert failures[0]["detail"] == (
        "sent servo 2 = 128 (01 80 AA), got echo of servo 1 = 40 (00 28 AA)"
    )
    for name in CLASS_NAMES:
        assert name not in sweep.out + sweep.err + send.out + send.err


def test_check_piped_fits_80_columns_with_every_frame_on_its_row(cli) -> None:
    run = cli("check", "--boot-wait", "0", "--port", "fapemu://?baud=0&drop=3", "--no-record")
    assert run.code == 1
    lines = run.out.splitlines()
    assert all(len(line.rstrip()) <= 80 for line in lines), max(lines, key=len)
    verdicts = ("PASS", "FAIL", "NOT RUN")
    rows = {line.split()[0]: line for line in lines if line.rstrip().endswith(verdicts)}
    assert len(rows) == 13
    assert "05 80 80 00 aa   05 80 80 00 aa   PASS" in rows["5"]  # hex whole, on its row
    assert "06 00 00 00 aa   timeout          FAIL" in rows["10"]
    # What a failed check wanted is said once, under the table, on one line.
    assert (
        " 3 set servo 3 (throttle): expected echo of servo 3 = 0, got no reply (timeout)" in lines
    )
