"""`decode` of a console session counts what the console counts: the board's 0xFE to a
mode probe or a failsafe frame while it says SAFETY PILOT confirms the mode (the log's
`probes refused (0xFE)`), not a board error (issue 20's audit: a pre-flight capture's
STOP in MANUAL left `board errors: safety pilot (0xFE) x4` in decode, 0 in `captures`)."""

from __future__ import annotations

import asyncio
import json
from pathlib import Path
from typing import Any

import pytest
from textual.pilot import Pilot
from tui_support import armed, drive, fast_app, until

from fap_console.cli import main


def test_probes_and_a_failsafe_refused_in_safety_pilot_are_no_board_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    capture = tmp_path / "session.jsonl"
    app = fast_app(record=str(capture))

    async def scenario(pilot: Pilot[Any]) -> None:
        await armed(pilot)  # the board holds the failsafe values: the console probes with them
        board = app.session.board()
        assert board is not None
        board.set_mode("manual")  # the safety pilot takes over
        counters = app.client.snapshot
        await until(pilot, lambda: counters().counters.probe_refusals >= 3, "probes refused")
        await pilot.press("space")  # STOP: the failsafe frames, refused by the safety pilot
        await until(pilot, lambda: counters().counters.probe_refusals >= 7, "the failsafe too")
        assert not any(counters().counters.errors.values()), counters().counters.errors
        await app.action_quit()

    drive(app, scenario)
    asyncio.set_event_loop(asyncio.new_event_loop())  # drive's loop is closed
    capsys.readouterr()
    assert main(["decode", str(capture), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert summary["errors"] == {} and summary["probe_refusals"] >= 6, summary
