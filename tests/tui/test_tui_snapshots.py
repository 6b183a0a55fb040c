"""Snapshot tests: what the console shows, screen by screen, at 80x24 and 120x40.

Every source of change is off: a manual monotonic clock (round trips read 0 ms,
rates stand still, polls and probes happen only when the test steps it), a wall
clock that follows it from a fixed moment, TZ=UTC, fixed safety-pilot sticks,
no capture file, no blink, no animation, sparklines sampled only by the test,
and every state reached by waiting on the client, never on time.
"""

from __future__ import annotations

import asyncio
import shutil
import time
from collections.abc import Awaitable, Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from textual.pilot import Pilot
from tui_support import DEADLINE, ManualClock, WallClock, badge, say_yes, until

import emulator
import fap_console.link.thread
from fap_console.config import ConsoleConfig
from fap_console.protocol import ReplyDecoder
from fap_console.state import ArmState, Control
from fap_console.testing import STEADY, is_current
from fap_console.tui.app import ConsoleApp, create_app
from fap_console.tui.screens.confirm import ArmConfirm, UnlockConfirm

STICKS = "40,200,90,160"
SMALL = (80, 24)
BIG = (120, 40)
STEP = 2.0
"""Seconds the manual clock moves to let one poll (and one probe, if armed) happen."""
SPARK_SAMPLES = 24

Scenario = Callable[[Pilot[Any]], Awaitable[None]]


def snap_app(port: str | None = None) -> ConsoleApp:
    clock = ManualClock()
    app = create_app(
        port,
        ConsoleConfig(),
        clock=clock,
        wall_clock=WallClock(clock),
        record=False,
        emulator=f"baud=0&rc={STICKS}",
        spark_hz=0,
        **STEADY,
    )
    app.test_clock = clock  # type: ignore[attr-defined]
    return app


async def settle(pilot: Pilot[Any]) -> None:
    """Wait until the client is idle and every pane shows its latest state."""
    app = pilot.app
    assert isinstance(app, ConsoleApp)

    def idle() -> bool:
        snap = app.client.snapshot()
        counters = snap.counters
        writes_done = (
            snap.arm is not ArmState.ARMED
            or snap.control is not Control.AUTOPILOT
            or all(s.acknowledged == s.commanded for s in snap.servos)
        )
        return counters.tx_frames == counters.rx_frames and writes_done and is_current(app)

    # Idle, and still idle a few link-thread ticks later: a frame that follows the
    # last reply (the next poll request, a probe) would have moved seq by then.
    deadline = time.monotonic() + DEADLINE
    while time.monotonic() < deadline:
        await until(pilot, idle, "the client and the screen to settle")
        seq = app.client.snapshot().seq
        await pilot.pause(0.06)
        if app.client.snapshot().seq == seq and idle():
            return
    raise AssertionError("the client never stayed idle")


async def step(pilot: Pilot[Any]) -> None:
    """Move the manual clock: one poll (and a probe when armed) goes out, then settle."""
    app = pilot.app
    await settle(pilot)
    before = app.client.snapshot().counters.tx_frames
    app.test_clock.advance(STEP)  # type: ignore[attr-defined]
    await until(
        pilot, lambda: app.client.snapshot().counters.tx_frames >= before + 2, "a poll after a step"
    )
    await settle(pilot)


async def connected(pilot: Pilot[Any]) -> None:
    app = pilot.app
    await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
    await until(
        pilot, lambda: app.client.snapshot().servos[3].readback is not None, "first read-back"
    )
    await settle(pilot)


async def arm(pilot: Pilot[Any]) -> None:
    app = pilot.app
    await say_yes(pilot, ArmConfirm, "a")
    await until(pilot, lambda: badge(app, "arm") == "ARMED", "ARMED")
    await until(
        pilot,
        lambda: tuple(s.acknowledged for s in app.client.snapshot().servos) == app.config.failsafe,
        "failsafe echoed",
    )
    await settle(pilot)


async def press_settled(pilot: Pilot[Any], *keys: str) -> None:
    """Press keys one at a time, letting each write be answered (no coalescing by timing)."""
    for key in keys:
        await pilot.press(key)
        await settle(pilot)


def sample(app: ConsoleApp, n: int = SPARK_SAMPLES) -> None:
    for _ in range(n):
        app.sample_sparklines()


# -- scenarios ------------------------------------------------------------------------


async def startup(pilot: Pilot[Any]) -> None:
    await connected(pilot)
    await step(pilot)
    sample(pilot.app)
    await settle(pilot)


async def armed_moved(pilot: Pilot[Any]) -> None:
    await connected(pilot)
    await arm(pilot)
    # Coalesced or not, these end in the same values; only the wire share could
    # tell, and the step below starts a fresh one-second window for it.
    await pilot.press("end", "down", "home", "down", *["shift+right"] * 3, "down", "left")
    await step(pilot)
    sample(pilot.app)
    await press_settled(pilot, "1")


async def safety_pilot(pilot: Pilot[Any]) -> None:
    app = pilot.app
    await connected(pilot)
    await arm(pilot)
    await press_settled(pilot, "right")
    await pilot.press("m")
    await press_settled(pilot, "right")
    await until(pilot, lambda: badge(app, "control") == "SAFETY PILOT", "SAFETY PILOT")
    await step(pilot)
    sample(app)
    await settle(pilot)


async def errors(pilot: Pilot[Any]) -> None:
    app = pilot.app
    await connected(pilot)
    board = app.session.board()
    board.set_fault("garbage", 2)
    await press_settled(pilot, "r")
    board.clear_faults()
    await asyncio.to_thread(app.client.request_raw, bytes([0x00, 0x80, 0x55]))
    await settle(pilot)
    sample(app, 4)
    await settle(pilot)


async def traffic(pilot: Pilot[Any]) -> None:
    await connected(pilot)
    await arm(pilot)
    await press_settled(pilot, "right", "right", "t")
    await step(pilot)
    sample(pilot.app, 8)
    await settle(pilot)


async def disconnected(pilot: Pilot[Any]) -> None:
    app = pilot.app
    await connected(pilot)
    await arm(pilot)
    sample(app, 8)
    app.session.board().unplug()
    await until(
        pilot, lambda: "could not open" in app.client.snapshot().link_detail, "a failed reopen"
    )
    await settle(pilot)


async def help_screen(pilot: Pilot[Any]) -> None:
    await connected(pilot)
    await pilot.press("question_mark")
    await settle(pilot)


async def bad_port(pilot: Pilot[Any]) -> None:
    app = pilot.app
    await until(pilot, lambda: "could not open" in app.client.snapshot().link_detail, "why")
    await settle(pilot)


async def deadman_warning(pilot: Pilot[Any]) -> None:
    """Armed, then 110 s without a key (the console's polls and probes go on)."""
    app = pilot.app
    await connected(pilot)
    await arm(pilot)
    before = app.client.snapshot().counters.tx_frames
    app.test_clock.advance(110.0)  # type: ignore[attr-defined]
    await until(
        pilot, lambda: app.client.snapshot().counters.tx_frames >= before + 2, "a poll and a probe"
    )
    await settle(pilot)


CRASH = Path("/tmp/fap-console-snapshots/link-thread-crash.txt")
"""Where the FAULT scenario's crash file is moved to, so the log names the same path each run."""


def internal_error(monkeypatch: pytest.MonkeyPatch) -> Scenario:
    """Armed with the throttle up, then the reply decoder raises on the link thread."""

    async def scenario(pilot: Pilot[Any]) -> None:
        app = pilot.app
        await connected(pilot)
        await arm(pilot)
        await say_yes(pilot, UnlockConfirm, "u")
        await press_settled(pilot, "3", *["shift+right"] * 2)
        real = fap_console.link.thread.write_crash_file

        def stable(where: str, error: BaseException) -> Path | None:
            path = real(where, error)
            if path is None:
                return None
            CRASH.parent.mkdir(parents=True, exist_ok=True)
            shutil.move(path, CRASH)
            return CRASH

        def feed(self: ReplyDecoder, data: bytes) -> Any:
            raise RuntimeError("injected fault in the reply decoder")

        monkeypatch.setattr(fap_console.link.thread, "write_crash_file", stable)
        monkeypatch.setattr(ReplyDecoder, "feed", feed)
        app.test_clock.advance(STEP)  # type: ignore[attr-defined]  # a poll, whose reply raises
        await until(pilot, lambda: badge(app, "link") == "FAULT", "FAULT")
        await until(pilot, lambda: is_current(app), "the screen to show the fault")
        sample(app)
        await until(pilot, lambda: is_current(app), "the screen to show the fault")

    return scenario


NAMED = "fapemu://snapboard?baud=0&rc=" + STICKS
"""A named emulated board, so the disconnect message names a board that is always the same."""
BAD_PORT = "socket://127.0.0.1:1"
"""Refused on every machine: the one-line reason does not depend on which ports exist."""


@pytest.fixture(autouse=True)
def _fresh_named_board() -> Iterator[None]:
    emulator.forget_board("snapboard")
    yield
    emulator.forget_board("snapboard")


def check(snap_compare: Any, scenario: Scenario, size: tuple[int, int], port: str | None = None):
    assert snap_compare(snap_app(port), run_before=scenario, terminal_size=size)


class TestMainScreen:
    def test_startup_disarmed(self, snap_compare: Any) -> None:
        check(snap_compare, startup, SMALL)

    def test_startup_disarmed_big(self, snap_compare: Any) -> None:
        check(snap_compare, startup, BIG)

    def test_armed_autopilot_servos_moved(self, snap_compare: Any) -> None:
        check(snap_compare, armed_moved, SMALL)

    def test_armed_autopilot_servos_moved_big(self, snap_compare: Any) -> None:
        check(snap_compare, armed_moved, BIG)


class TestSafetyPilot:
    def test_safety_pilot_readbacks_and_0xfe(self, snap_compare: Any) -> None:
        check(snap_compare, safety_pilot, SMALL)

    def test_safety_pilot_readbacks_and_0xfe_big(self, snap_compare: Any) -> None:
        check(snap_compare, safety_pilot, BIG)


class TestErrorLog:
    def test_checksum_and_garbage(self, snap_compare: Any) -> None:
        check(snap_compare, errors, SMALL)


class TestTrafficPane:
    def test_traffic_open(self, snap_compare: Any) -> None:
        check(snap_compare, traffic, SMALL)

    def test_traffic_beside_the_log_big(self, snap_compare: Any) -> None:
        check(snap_compare, traffic, BIG)


class TestLink:
    def test_disconnected(self, snap_compare: Any) -> None:
        check(snap_compare, disconnected, SMALL, NAMED)

    def test_disconnected_big(self, snap_compare: Any) -> None:
        check(snap_compare, disconnected, BIG, NAMED)

    def test_bad_port_at_startup(self, snap_compare: Any) -> None:
        check(snap_compare, bad_port, SMALL, BAD_PORT)


class TestDeadman:
    def test_deadman_warning(self, snap_compare: Any) -> None:
        check(snap_compare, deadman_warning, SMALL)


class TestFault:
    def test_internal_error_on_the_link_thread(
        self, snap_compare: Any, monkeypatch: pytest.MonkeyPatch
    ) -> None:
        check(snap_compare, internal_error(monkeypatch), SMALL)
        assert "RuntimeError: injected fault in the reply decoder" in CRASH.read_text()


class TestHelpScreen:
    def test_help(self, snap_compare: Any) -> None:
        check(snap_compare, help_screen, SMALL)


async def armed_small(pilot: Pilot[Any]) -> None:
    """Armed where the arm question shows (no key arms on a screen too small for it),
    then the terminal made small again."""
    small = pilot.app.size
    await pilot.resize_terminal(*SMALL)
    await connected(pilot)
    await arm(pilot)
    await pilot.resize_terminal(small.width, small.height)
    await settle(pilot)


class TestSmallTerminals:
    """Too small for the panes: the mode bar's words and a line saying so (issue 8)."""

    def test_armed_40x12(self, snap_compare: Any) -> None:
        check(snap_compare, armed_small, (40, 12))

    def test_armed_80x14(self, snap_compare: Any) -> None:
        check(snap_compare, armed_small, (80, 14))
