"""The dead-man in the console: armed and no key for `deadman` s, it warns, then STOPs.

On a manual clock (the client's and the dead-man's): the console's own probes and
polls go out as the clock moves and never count as the operator; only keys do.
Once for real through a pty with `--deadman 2`, the screen read with pyte.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any

import pytest
from pty_console import arm, console_on_a_terminal, frames, stop, unlock_throttle, wait
from pty_screen import Screen
from textual.pilot import Pilot
from textual.widgets import Static
from tui_support import (
    FAST,
    ManualClock,
    badge,
    board_of,
    cursor_now,
    log_text,
    say_yes,
    sent_writes,
    shown,
    until,
)

from fap_console.capture.records import read_capture
from fap_console.config import ConsoleConfig
from fap_console.protocol import RequestDecoder, ServoEcho, SetServo
from fap_console.testing import STEADY
from fap_console.tui.app import ConsoleApp, create_app
from fap_console.tui.screens.confirm import ArmConfirm, UnlockConfirm
from fap_console.tui.widgets.errorlog import ErrorLog

FAILSAFE = ConsoleConfig().failsafe


def clocked_app(name: str, deadman: float) -> tuple[ConsoleApp, ManualClock]:
    clock = ManualClock()
    app = create_app(
        f"fapemu://{name}?{FAST}",
        ConsoleConfig(deadman=deadman),
        clock=clock,
        record=False,
        **STEADY,
        spark_hz=0,
    )
    return app, clock


def detail(app: ConsoleApp) -> str:
    return shown(app.query_one("#mode-detail", Static))


async def arm_and_move(pilot: Pilot[Any]) -> None:
    app = pilot.app
    assert isinstance(app, ConsoleApp)
    await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
    await say_yes(pilot, ArmConfirm, "a")
    await until(pilot, lambda: badge(app, "arm") == "ARMED", "ARMED")
    await say_yes(pilot, UnlockConfirm, "u")
    await pilot.press("3", "c")  # the throttle unlocked and up: the board holds it
    board = board_of(app)
    await until(pilot, lambda: board.commanded[2] == 128, "the throttle held at 128")


async def advance(pilot: Pilot[Any], clock: ManualClock, seconds: float, step: float = 10.0):
    """Move the clock in steps; after each, the console's own traffic (polls, probes)."""
    app = pilot.app
    assert isinstance(app, ConsoleApp)
    left = seconds
    while left > 1e-9:
        dt = min(step, left)
        # Jump only with nothing in flight: a request still unanswered when the clock
        # jumps 10 s has timed out before its reply is read (a loaded machine's link
        # thread is slow to read it), and the test waited for polls that never came.
        await until(
            pilot,
            lambda: (c := app.client.snapshot().counters).tx_frames == c.rx_frames,
            "nothing in flight",
        )
        before = app.client.snapshot().counters.tx_frames
        clock.advance(dt)
        left -= dt
        await until(
            pilot,
            lambda before=before: app.client.snapshot().counters.tx_frames > before,
            "a poll or probe after the clock moved",
        )
        await pilot.pause()


def test_no_key_while_armed_warns_for_ten_seconds_then_stops() -> None:
    name = f"deadman-{os.getpid()}"
    app, clock = clocked_app(name, 120)
    board = board_of(app)

    async def scenario(pilot: Pilot[Any]) -> None:
        await arm_and_move(pilot)
        cursor = cursor_now(app)
        await advance(pilot, clock, 100)
        assert sent_writes(app, cursor), "no probe went out: the test proves nothing"
        assert not detail(app).startswith("no key")
        await advance(pilot, clock, 10)
        want = "no key for 110 s: STOP in 10 s, any key keeps control"
        await until(pilot, lambda: detail(app) == want, "the warning")
        await pilot.press("ctrl+l")  # any key: a fresh 120 s
        await until(pilot, lambda: not detail(app).startswith("no key"), "the warning gone")
        await advance(pilot, clock, 119)
        want = "no key for 119 s: STOP in 1 s, any key keeps control"
        await until(pilot, lambda: detail(app) == want, "the warning again")
        assert badge(app, "arm") == "ARMED" and board.commanded[2] == 128
        await advance(pilot, clock, 1)
        await until(pilot, lambda: badge(app, "arm") == "DISARMED", "DISARMED")
        await until(pilot, lambda: tuple(board.commanded) == FAILSAFE, "the failsafe on the board")
        log = app.query_one(ErrorLog)
        want = "dead-man: no key for 120 s while armed: STOP (failsafe), DISARMED"
        await until(pilot, lambda: want in log_text(log), "the reason in the log")
        assert not detail(app).startswith("no key")

    _drive(app, scenario)


def test_zero_turns_the_dead_man_off() -> None:
    app, clock = clocked_app(f"deadman-off-{os.getpid()}", 0)

    async def scenario(pilot: Pilot[Any]) -> None:
        await arm_and_move(pilot)
        await advance(pilot, clock, 1000, step=100)
        assert badge(app, "arm") == "ARMED"
        assert not detail(app).startswith("no key")

    _drive(app, scenario)


def _drive(app: ConsoleApp, scenario: Any) -> None:
    import asyncio

    async def main() -> None:
        async with app.run_test(size=(80, 24)) as pilot:
            await scenario(pilot)

    asyncio.run(main())


@pytest.mark.pty
def test_the_real_console_stops_two_seconds_after_the_last_key(tmp_path: Path) -> None:
    capture = tmp_path / "capture.jsonl"
    term, proc = console_on_a_terminal(tmp_path, "fapemu://?baud=0", capture, "--deadman", "2")
    on_screen = Screen(term).has

    try:
        arm(term)
        wait(lambda: ServoEcho(4, FAILSAFE[3]) in frames(capture, "rx"), "the arming failsafe")
        unlock_throttle(term)
        os.write(term.master, b"3c")
        last_key = time.time()
        wait(lambda: ServoEcho(3, 128) in frames(capture, "rx"), "the throttle moved")
        wait(lambda: on_screen("STOP in 1 s, any key keeps control"), "the warning on screen")
        wait(lambda: on_screen(" DISARMED "), "DISARMED on screen")
        wait(lambda: on_screen("dead-man: no key for 2 s"), "the reason in the log")
        os.write(term.master, b"q")
        assert proc.wait(20) == 0
    finally:
        stop(proc, term)
    # The throttle's failsafe (0) after it went up, on the wire no sooner than 2 s after the
    # last key: nothing else sends it (the mode probe re-sends servo 1's value). How soon
    # after is the dead-man's own test on virtual time (tests/test_deadman.py): here a
    # loaded machine only adds.
    decoder = RequestDecoder()
    moved_at = None
    for record in read_capture(capture):
        if record.dir != "tx":
            continue
        for frame in decoder.feed(record.data):
            if frame == SetServo(3, 128):
                moved_at = record.t
            elif moved_at is not None and frame == SetServo(3, FAILSAFE[2]):
                took = record.t - last_key
                assert took >= 1.9, f"failsafe {took:.2f} s after the last key"
                return
    raise AssertionError("no failsafe after the throttle moved")
