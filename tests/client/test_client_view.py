"""Both clients a console can view satisfy `ClientView`, as mypy sees it (issue 17): the
live `BoardClient` and the replay's, with no `type: ignore`; a client missing an intent
does not (so the check can fail)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

PROGRAM = '''
from fap_console.client import BoardClient, ClientView
from fap_console.tui.replay import ReplayClient


class NoStop:
    """A client a view could not STOP."""

    def __init__(self, live: ReplayClient) -> None:
        self.live = live


def views(live: BoardClient, replay: ReplayClient) -> list[ClientView]:
    return [live, replay]


def broken(client: NoStop) -> ClientView:
    return client  # the one error expected
'''


def test_the_live_and_the_replay_client_are_client_views(tmp_path: Path) -> None:
    program = tmp_path / "views.py"
    program.write_text(PROGRAM.lstrip("\n"))
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "mypy",
            "--no-incremental",
            "--cache-dir",
            "/dev/null",
            "--follow-imports",
            "silent",
            str(program),
        ],
        cwd=ROOT,
        capture_output=True,
        text=True,
    )
    errors = [line for line in result.stdout.splitlines() if ": error:" in line]
    assert len(errors) == 1, result.stdout + result.stderr
    line = PROGRAM.lstrip("\n").splitlines().index("    return client  # the one error expected")
    assert f"views.py:{line + 1}: error: Incompatible return value type" in errors[0]
    assert '"NoStop"' in errors[0] and '"ClientView"' in errors[0]
