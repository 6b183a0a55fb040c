"""The console's start: what `fap-console replay` loads, and the garbage collector held
until the first screen is up (issue 18: the first screen within 1 s of a 2-core machine's CPU).

A replay's first screen waited for imports it never uses (the built-in emulator, the live
client's link thread, `importlib.metadata`, a TOML parser with no config file to read, the
preflight's stick analysis) and for the garbage collector walking start-up's objects
again and again (0.15 s of about 1 s). Both are held off here as a user meets them: the
command in a process of its own on a pseudo-terminal, or the apps as they start.
"""

from __future__ import annotations

import asyncio
import gc
import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from pty_console import DEADLINE, Terminal, start_console, wait
from tui_support import fast_app

from fap_console import collector
from fap_console.config import ConsoleConfig
from fap_console.replay.player import Player
from fap_console.replay.source import CaptureSource
from fap_console.testing import STEADY
from fap_console.tui.app import ConsoleApp
from fap_console.tui.replay import ReplayApp

CAPTURE = Path(__file__).parents[1] / "replay" / "data" / "bench.jsonl"

AS_RUN = """
import atexit, gc, json, sys
out = sys.argv[1]
def report():
    with open(out, "w") as f:
        json.dump(sorted(sys.modules), f)
atexit.register(report)
sys.argv = ["fap-console", *sys.argv[2:]]
from fap_console.cli import main
sys.exit(main())
"""
"""`fap-console ARGS` as the console script runs it (`main()` on the process's own
command line), writing the names of every module it loaded to a file as it exits."""

NEVER_IN_A_REPLAY = {
    "emulator": "the built-in emulator (a replay opens no port)",
    "fap_console.client.facade": "the live client (a replay plays the core on captured bytes)",
    "fap_console.link.thread": "the link thread",
    "fap_console.preflight": "the preflight",
    "importlib.metadata": "installed packages' metadata (for textual's version)",
    "tomllib": "the TOML parser, with no config file given",
}


def test_a_replay_loads_nothing_it_does_not_use(tmp_path: Path) -> None:
    out = tmp_path / "modules.json"
    term = Terminal(24, 80)
    term.start()
    proc = start_console(term, ["-c", AS_RUN, str(out), "replay", str(CAPTURE)], tmp_path)
    try:
        wait(lambda: term.seen(b"REPLAY"), "the replay's first screen")
        term.press(b"q")
        assert proc.wait(DEADLINE) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        term.hang_up()
    modules = set(json.loads(out.read_text()))
    assert "fap_console.tui.replay" in modules  # it did show the replay
    loaded = {name: why for name, why in NEVER_IN_A_REPLAY.items() if name in modules}
    assert not loaded, f"a replay loaded {loaded}"


@pytest.fixture
def held() -> Iterator[None]:
    """The collector held, as the command line holds it at its start."""
    collector.hold()
    try:
        yield
    finally:
        collector.release()
        gc.enable()


def _replay() -> ConsoleApp:
    player = Player(CaptureSource.open(CAPTURE), ConsoleConfig())
    return ReplayApp(player, player.port.split("?", 1)[0], **{**STEADY, "spark_hz": 0})


@pytest.mark.parametrize("make", [_replay, fast_app], ids=["replay", "console"])
def test_the_collector_is_back_once_the_first_screen_is_up(held: None, make: Any) -> None:
    """A long session collects its garbage: the screen that held the collector off for its
    start gives it back after its first frame, with start-up's objects frozen (never walked
    by a collection again)."""
    assert not gc.isenabled()
    app = make()

    async def main() -> None:
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.pause()  # the first frame, and what waited for it
            assert gc.isenabled()
            assert gc.get_freeze_count() > 0

    asyncio.run(main())


def test_a_command_with_no_screen_collects_from_its_start() -> None:
    """`decode` (any command but the console's and the replay's screens) runs with the
    collector: a sweep of hours makes garbage all along."""
    script = """
import contextlib, gc, io, sys
sys.argv = ["fap-console", "decode", sys.argv[1]]
from fap_console.cli import main
collections = []
gc.callbacks.append(lambda phase, info: collections.append(phase))
with contextlib.redirect_stdout(io.StringIO()):
    code = main()
print(code, collections.count("start"))
"""
    done = subprocess.run(
        [sys.executable, "-c", script, str(CAPTURE)],
        capture_output=True,
        text=True,
        timeout=DEADLINE,
        check=True,
    )
    code, collections = done.stdout.split()
    assert code == "0"
    assert int(collections) > 0, "decode ran with the collector held"
