"""With --json, every failure ends in one JSON object on stdout: "ok": false and the error line."""

from __future__ import annotations

import json
import signal
from pathlib import Path

import pytest
from processes import console, signal_after_lines

FAILURES = [
    ["send", "--port", "fapemu://?baud=0&drop=all", "1", "2"],
    ["send", "--port", "fapemu://?baud=0&mode=manual", "1", "2"],
    ["fast-write", "--port", "fapemu://?baud=0&drop=all", "1", "2", "3"],
    ["read", "--port", "/dev/ttyFAP-does-not-exist"],
    ["read", "--port", "fapemu://?baud=0&drop=all", "--fast"],
    ["sweep", "--port", "fapemu://?baud=0&drop=all", "--servo", "1"],
    ["sweep", "--port", "fapemu://?baud=0&corrupt=5", "--servo", "1", "--step", "32"],
    ["sweep", "--port", "fapemu://?baud=0&mode=manual", "--servo", "1"],
    ["sweep", "--port", "fapemu://?baud=0", "--servo", "3"],
    ["check", "--port", "fapemu://?baud=0&drop=3"],
    ["decode", "/no/such/capture.jsonl"],
    ["send", "--port", "fapemu://?baud=0", "9", "2"],
]


@pytest.mark.parametrize("argv", FAILURES, ids=[" ".join(a) for a in FAILURES])
def test_a_failure_ends_in_a_json_object_with_ok_false_and_the_error(cli, argv: list[str]) -> None:
    flags = ["--json"] if argv[0] == "decode" else ["--json", "--no-record"]
    if "drop=all" in " ".join(argv):
        flags += ["--boot-wait", "0"]  # the silent board's own path (the wait has its tests)
    run = cli(argv[0], *flags, *argv[1:])
    assert run.code in (1, 2)
    final = json.loads(run.out.splitlines()[-1])
    assert final["ok"] is False
    assert run.error_line().endswith(final["error"])  # the same words as on stderr
    assert final["command"] == argv[0]


def test_send_json_without_an_answer_still_says_what_was_sent(cli) -> None:
    run = cli(
        "send",
        "--json",
        "--no-record",
        "--boot-wait",
        "0",
        "--port",
        "fapemu://?baud=0&drop=all",
        "2",
        "9",
    )
    (record,) = [json.loads(line) for line in run.out.splitlines()]
    assert (record["sent"], record["reply"], record["servos"], record["values"]) == (
        "0109aa",
        None,
        [2],
        [9],
    )


@pytest.mark.parametrize(
    "argv",
    [
        ["send", "--port", "/dev/ttyFAP-does-not-exist", "2", "9"],
        ["fast-write", "--port", "socket://127.0.0.1:1", "1", "2", "0"],
    ],
    ids=["no such device", "connection refused"],
)
def test_a_command_whose_port_never_opened_sent_nothing(cli, argv: list[str]) -> None:
    run = cli(argv[0], "--json", "--no-record", *argv[1:])
    assert run.code == 1
    (record,) = [json.loads(line) for line in run.out.splitlines()]
    assert (record["sent"], record["reply"], record["ok"]) == (None, None, False)


def test_checks_that_were_not_run_sent_nothing(cli) -> None:
    run = cli(
        "check", "--json", "--no-record", "--boot-wait", "0", "--port", "fapemu://?baud=0&drop=all"
    )
    assert run.code == 1
    lines = [json.loads(line) for line in run.out.splitlines()[:-1]]
    ran = [line for line in lines if line["ran"]]
    not_run = [line for line in lines if not line["ran"]]
    assert ran and not_run  # it gives up after a few timeouts in a row
    assert all(isinstance(line["sent"], str) for line in ran)
    assert all(line["sent"] is None for line in not_run)


def test_a_sweep_that_stops_early_prints_its_summary(cli) -> None:
    run = cli("sweep", "--json", "--no-record", "--port", "fapemu://?baud=0&mode=manual",
              "--servo", "2")  # fmt: skip
    final = json.loads(run.out.splitlines()[-1])
    assert final["error"] == "safety pilot took control at frame 1: sweep stopped"
    assert (final["verified"], final["frames"]) == (0, 767)
    assert final["failsafe"] == {"servo": 2, "value": 128, "ok": False}


def test_an_interrupted_sweep_prints_its_partial_summary(tmp_path: Path) -> None:
    capture = tmp_path / "c.jsonl"
    proc = console(
        "sweep", "--json", "--port", "fapemu://", "--record", str(capture), "--servo", "1",
        "--repeat", "50",
    )  # fmt: skip
    out, err = signal_after_lines(proc, capture, 20, signal.SIGINT)
    assert proc.returncode == 130
    final = json.loads(out.splitlines()[-1])
    assert (final["ok"], final["error"]) == (False, "interrupted")
    assert 0 < final["verified"] < final["frames"]
    assert final["failsafe"] == {"servo": 1, "value": 128, "ok": True}
