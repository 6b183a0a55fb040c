"""The pre-flight report keeps the check's part of the console's capture; the part starts
and ends where no exchange is under way, so a clean check's slice replays with no errors
(issue 20's audit: a slice cut between a poll and its reply opened with `rx 06 00 00 00
aa ... (answers no request)`, counted as an error by `captures` and UNMATCHED by the
replay; it closed on `no reply to fast read servos 1-3 ... before the capture closed`)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from fap_console.capture.records import read_capture
from fap_console.cli import main
from fap_console.config import ConsoleConfig
from fap_console.preflight import report as reports
from fap_console.replay.summary import summarize

SWEEP = Path(__file__).resolve().parents[2] / "docs" / "sweep-capture.jsonl"
"""A clean session on the emulator (0 errors), each reply read a byte at a time."""
RECORDS = list(read_capture(SWEEP))
CUTS = [
    (r.t + after.t) / 2  # after a request went out, before the first byte of its reply
    for r, after in zip(RECORDS, RECORDS[1:], strict=False)
    if r.dir == "tx" and after.dir == "rx" and after.data
][5::25]


def test_the_session_is_clean_and_has_exchanges_to_cut() -> None:
    assert summarize(SWEEP, ConsoleConfig()).errors == 0
    assert len(CUTS) >= 4


@pytest.mark.parametrize("start", CUTS)
def test_a_slice_cut_mid_exchange_replays_with_no_errors(tmp_path: Path, start: float) -> None:
    end = RECORDS[-2].t
    mine = tmp_path / reports.CAPTURE
    reports.slice_capture(SWEEP, mine, start, end)
    summary = summarize(mine, ConsoleConfig())
    assert summary.errors == 0, [r.extra or r.data.hex() for r in read_capture(mine)][:6]
    kept = [r[:3] for r in read_capture(mine) if r.data]  # (t, dir, data)
    # The check's exchanges are all there but the one under way when it began.
    after = [r[:3] for r in RECORDS if r.data and start <= r.t <= end]
    assert kept and kept[0][1] == "tx"
    assert kept == after[len(after) - len(kept) :]
    assert kept[0][0] - start < 0.5


def decoded(capture: Path, capsys: pytest.CaptureFixture[str]) -> dict[str, object]:
    capsys.readouterr()
    assert main(["decode", str(capture), "--json"]) == 0
    summary: dict[str, object] = json.loads(capsys.readouterr().out.splitlines()[-1])
    return summary


@pytest.mark.parametrize("end", CUTS)
def test_a_slice_ended_mid_exchange_closes_on_no_request_unanswered(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], end: float
) -> None:
    start = RECORDS[1].t
    mine = tmp_path / reports.CAPTURE
    reports.slice_capture(SWEEP, mine, start, end)
    summary = decoded(mine, capsys)
    assert (summary["no_reply"], summary["unmatched_replies"], summary["errors"]) == (0, 0, {})
    assert summarize(mine, ConsoleConfig()).errors == 0
    kept = [r[:3] for r in read_capture(mine) if r.data]
    before = [r[:3] for r in RECORDS if r.data and start <= r.t <= end]
    # All but the request under way at the end (and its reply's first bytes).
    assert kept == before[: len(kept)] and 1 <= len(before) - len(kept) <= 3
