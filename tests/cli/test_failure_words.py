"""A failure is named with the client's words for it, the same in every field and line."""

from __future__ import annotations

import json

CORRUPT = "reply with bad checksum"  # ErrorKind.CORRUPT_REPLY, as the error counts say it


def _records(out: str) -> tuple[list[dict], dict]:
    lines = [json.loads(line) for line in out.splitlines()]
    return lines[:-1], lines[-1]


def test_a_sweep_with_damaged_replies_names_them_as_its_error_counts_do(cli) -> None:
    run = cli(
        "sweep", "--json", "--no-record", "--servo", "1", "--step", "64",
        "--port", "fapemu://?baud=0&corrupt=5",
    )  # fmt: skip
    events, summary = _records(run.out)
    assert run.code == 1
    failures = [e for e in events if e["event"] == "failure"]
    assert failures and {f["error"] for f in failures} == {CORRUPT}
    assert summary["failed"] == {CORRUPT: len(failures)}
    assert set(summary["failed"]) <= set(summary["errors"])
    assert f"({CORRUPT} x{len(failures)})" in summary["error"]
    assert "timeout" not in summary["error"]
    assert run.error_line().endswith(summary["error"])


def test_a_sweep_whose_every_reply_is_damaged_stops_after_5_saying_so(cli) -> None:
    run = cli(
        "sweep", "--no-record", "--boot-wait", "0", "--servo", "1",
        "--port", "fapemu://?baud=0&corrupt=1",
    )  # fmt: skip
    assert run.code == 1
    line = run.error_line()
    assert f"no valid answer to 5 frames in a row ({CORRUPT} x5; 0 verified" in line
    assert "arrive damaged" in line


def test_a_sweep_on_a_silent_board_still_says_timeout(cli) -> None:
    run = cli(
        "sweep", "--json", "--no-record", "--boot-wait", "0", "--servo", "1",
        "--port", "fapemu://?baud=0&drop=all",
    )  # fmt: skip
    _, summary = _records(run.out)
    assert summary["failed"] == {"timeout": 5}
    assert "no answer to 5 frames in a row" in summary["error"]


def test_check_names_a_damaged_reply_as_one_and_goes_on(cli) -> None:
    run = cli("check", "--json", "--no-record", "--port", "fapemu://?baud=0&corrupt=3")
    events, summary = _records(run.out)
    checks = [e for e in events if "check" in e]
    assert len(checks) == 13 and summary["not_run"] == 0
    got = [c["got"] for c in checks if not c["pass"]]
    assert got and set(got) == {CORRUPT}
    # Damaged answers are answers: every check still ran (none "board not answering").
    assert all(c["ran"] for c in checks)
    assert run.error_line().endswith(summary["error"])
