"""Board subcommands through a real pseudo-terminal: `fap-emulator --pty` at 9600 baud."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytestmark = pytest.mark.pty


def test_send_fast_write_and_read_through_a_pty(cli, pty_board: str) -> None:
    sent = cli("send", "--port", pty_board, "--no-record", "--json", "4", "200")
    assert sent.code == 0, sent.err
    assert json.loads(sent.out)["reply"] == "03c8aa"
    fast = cli("fast-write", "--port", pty_board, "--no-record", "--json", "--yes", "7", "8", "9")
    assert fast.code == 0, fast.err
    read = cli("read", "--port", pty_board, "--no-record", "--json")
    assert read.code == 0, read.err
    # In AUTO the board reports what the autopilot last commanded.
    assert json.loads(read.out)["values"] == [7, 8, 9, 200]
    rtt = json.loads(read.out)["rtt_ms"]
    assert rtt >= 6.0  # 3 bytes each way at 9600 baud cannot be faster than 6.25 ms


def test_sweep_and_check_through_a_pty(cli, pty_board: str, tmp_path: Path) -> None:
    sweep = cli(
        "sweep", "--port", pty_board, "--no-record", "--json", "--servo", "2", "--step", "32",
        "--window", "2",
    )  # fmt: skip
    assert sweep.code == 0, sweep.err
    record = json.loads(sweep.out)
    assert record["verified"] == record["frames"] == 25
    junit = tmp_path / "check.xml"
    check = cli("check", "--port", pty_board, "--no-record", "--junit", str(junit))
    assert check.code == 0, check.out + check.err
    suite = ET.parse(junit).getroot().find("testsuite")
    assert suite is not None and suite.get("tests") == "13" and suite.get("failures") == "0"


def test_a_capture_of_a_pty_run_decodes(cli, pty_board: str, tmp_path: Path) -> None:
    capture = tmp_path / "run.jsonl"
    run = cli("read", "--port", pty_board, "--fast", "--record", str(capture))
    assert run.code == 0
    decoded = cli("decode", "--json", str(capture))
    records = [json.loads(line) for line in decoded.out.splitlines()]
    # The request and its reply (headless commands do not poll). A fresh board
    # reads zeros, so the reply equals the request, as a loopback's would: one
    # fast read with other don't-care bytes tells them apart.
    # First the boot wait's read (the board answers it at once).
    assert [(r["dir"], r["hex"]) for r in records if r["kind"] == "frame"] == [
        ("tx", "06000000aa"),
        ("rx", "06000000aa"),
        ("tx", "06000000aa"),
        ("rx", "06000000aa"),
        ("tx", "065aa53caa"),
        ("rx", "06000000aa"),
    ]
    assert records[-1]["bad_lines"] == 0
