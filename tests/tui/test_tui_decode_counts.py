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
from fap_console.state import ErrorKind

REFUSALS = (ErrorKind.SAFETY_PILOT, ErrorKind.GENERAL, ErrorKind.CHECKSUM, ErrorKind.UNKNOWN_CODE)
"""The board's error frames: what a refused probe or failsafe frame would be counted as."""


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
        errors = counters().counters.errors
        # The board's refusals are not its errors. (Kinds a loaded machine's own stall can
        # make, a reply cut in two by the link thread's wait, are not the claim.)
        assert not any(errors.get(kind) for kind in REFUSALS), errors
        await app.action_quit()

    drive(app, scenario)
    asyncio.set_event_loop(asyncio.new_event_loop())  # drive's loop is closed
    capsys.readouterr()
    assert main(["decode", str(capture), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out.splitlines()[-1])
    assert not [kind for kind in summary["errors"] if "(0x" in kind], summary  # error frames
    assert summary["probe_refusals"] >= 6, summary
