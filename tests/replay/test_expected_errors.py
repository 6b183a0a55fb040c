"""Error answers a request was sent to get (issue 20 item 6): the check's deliberate bad
frames and, outside AUTO, its refused servo commands are counted apart from the board's
errors, live and in every reading of the capture (`captures`, the replay, `plot`,
`decode`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from fap_console.capture.records import read_capture
from fap_console.cli import main
from fap_console.config import ConsoleConfig
from fap_console.replay.engine import ReplayEngine
from fap_console.replay.series import plot_data
from fap_console.replay.source import CaptureSource
from fap_console.state import Counters, ErrorKind

BAD_FRAMES = {ErrorKind.CHECKSUM: 1, ErrorKind.GENERAL: 2}
"""`check`'s three deliberate bad frames: a bad checksum (0xFD), an unknown command and a
read index out of range (0xFF each)."""


def checked(tmp_path: Path, query: str) -> Path:
    capture = tmp_path / "check.jsonl"
    code = main(["check", "--port", f"fapemu://?baud=0&{query}", "--record", str(capture)])
    assert code == 0
    return capture


def replayed(capture: Path) -> Counters:
    engine = ReplayEngine(ConsoleConfig(), capture_path=str(capture))
    engine.feed(read_capture(capture))
    return engine.snapshot().counters


def listed_errors(capture: Path, capsys: pytest.CaptureFixture[str]) -> int:
    capsys.readouterr()
    assert main(["captures", str(capture.parent), "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    (row,) = [r for r in rows if r.get("path") == str(capture)]
    return int(row["errors"])


def decoded(capture: Path, capsys: pytest.CaptureFixture[str]) -> tuple[str, dict[str, Any]]:
    """`decode`'s summary line, and its JSON summary (`--json`)."""
    capsys.readouterr()
    assert main(["decode", str(capture)]) == 0
    text = capsys.readouterr().out.splitlines()[-1]
    assert main(["decode", str(capture), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert summary["kind"] == "summary"
    return text, summary


def by_name(counts: dict[ErrorKind, int]) -> dict[str, int]:
    """Counts as `decode` names them: `checksum (0xFD)`."""
    return {kind.value: n for kind, n in counts.items()}


@pytest.mark.parametrize(
    ("query", "expected"),
    [
        ("mode=auto", BAD_FRAMES),
        # In MANUAL its four servo commands and the fast write are refused, as it expects.
        ("mode=manual", {**BAD_FRAMES, ErrorKind.SAFETY_PILOT: 5}),
    ],
    ids=["auto", "manual"],
)
def test_the_checks_own_error_answers_are_no_board_errors(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    query: str,
    expected: dict[ErrorKind, int],
) -> None:
    capture = checked(tmp_path, query)
    sent = [r for r in read_capture(capture) if r.dir == "tx" and "expect" in r.extra]
    assert sent, "the capture says which frames expected an error answer"
    counters = replayed(capture)
    assert counters.expected == expected
    assert not {k: n for k, n in counters.errors.items() if n and k in expected}
    assert listed_errors(capture, capsys) == 0
    assert plot_data(CaptureSource.open(capture), ConsoleConfig()).errors == []
    text, summary = decoded(capture, capsys)
    assert summary["errors"] == {}
    assert summary["expected"] == by_name(expected)
    assert "board errors: none; expected in the check: " in text, text


def test_an_unexpected_error_answer_still_counts(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The same bad frames from a session that did not ask for them (an older capture, a
    hand-written script's raw bytes) are the board's errors, as before."""
    capture = checked(tmp_path, "mode=auto")
    older = tmp_path / "older.jsonl"
    with older.open("w") as out:
        for line in capture.read_text().splitlines():
            record = json.loads(line)
            record.pop("expect", None)
            out.write(json.dumps(record) + "\n")
    counters = replayed(older)
    assert counters.expected == {}
    assert {k: counters.errors.get(k, 0) for k in BAD_FRAMES} == BAD_FRAMES
    assert len(plot_data(CaptureSource.open(older), ConsoleConfig()).errors) >= 1
    text, summary = decoded(older, capsys)
    assert summary["errors"] == by_name(BAD_FRAMES) and summary["expected"] == {}
    assert "expected in the check" not in text
