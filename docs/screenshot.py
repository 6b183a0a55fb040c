"""Regenerate docs/screenshot.svg: the console armed on the built-in emulator, at 80x24.

Run from the repository root: `python docs/screenshot.py`. Look at the result before you
commit it (`rsvg-convert -o /tmp/x.png docs/screenshot.svg`). tests/tui/test_screenshot.py
renders it again and fails when the file is stale: the screen is made the same way every
time (a clock that moves only when told, fixed sticks, UTC, no capture file, nothing
blinking), so the file changes only when what the console shows does.
"""

from __future__ import annotations

import asyncio
import os
import threading
import time
from collections.abc import Callable
from pathlib import Path

from fap_console.state import ArmState
from fap_console.testing import STEADY, asked, is_current
from fap_console.tui.app import ConsoleApp, create_app

OUT = Path(__file__).with_name("screenshot.svg")
SIZE = (80, 24)
STICKS = "90,160,40,128"
SPARK_SAMPLES = 24
DEADLINE = 20.0


class StillClock:
    """A monotonic clock that moves only when told: round trips read 0 ms, rates stand."""

    def __init__(self) -> None:
        self._t = 1000.0
        self._lock = threading.Lock()

    def __call__(self) -> float:
        with self._lock:
            return self._t

    def advance(self, seconds: float) -> None:
        with self._lock:
            self._t += seconds


async def until(app: ConsoleApp, condition: Callable[[], object], what: str) -> None:
    deadline = time.monotonic() + DEADLINE
    while not condition():
        if time.monotonic() > deadline:
            raise TimeoutError(f"screenshot: timed out waiting for {what}")
        await asyncio.sleep(0.01)


async def settled(app: ConsoleApp) -> None:
    """The client idle (every frame answered, every write echoed) and the screen showing it,
    and still so a moment later."""

    def idle() -> bool:
        snap = app.client.snapshot()
        echoed = all(s.acknowledged == s.commanded for s in snap.servos)
        done = snap.counters.tx_frames == snap.counters.rx_frames
        return done and (snap.arm is not ArmState.ARMED or echoed) and is_current(app)

    while True:
        await until(app, idle, "the console to settle")
        seq = app.client.snapshot().seq
        await asyncio.sleep(0.06)
        if app.client.snapshot().seq == seq and idle():
            return


async def render() -> str:
    """The screenshot, as SVG text."""
    clock = StillClock()
    start = clock()
    app = create_app(
        record=False,
        emulator=f"baud=0&rc={STICKS}",
        clock=clock,
        wall_clock=lambda: 1797190890.0 + clock() - start,
        spark_hz=0,
        **STEADY,
    )
    async with app.run_test(size=SIZE) as pilot:
        snap = app.client.snapshot
        await until(app, lambda: snap().link == "CONNECTED", "CONNECTED")
        await until(app, lambda: snap().servos[3].readback is not None, "the first read-back")
        await settled(app)
        await pilot.press("a")
        await asked(app)  # only a key typed after the question answers it
        await pilot.press("y")  # arm: the failsafe values first
        await until(app, lambda: snap().arm == "ARMED", "ARMED")
        await settled(app)
        for key in ("shift+right", "shift+right", "down", "shift+left", "3", "end", "t"):
            await pilot.press(key)  # the throttle's end is refused: it is LOCKED
            await settled(app)
        before = snap().counters.tx_frames
        clock.advance(2.0)  # one poll of the read-backs
        await until(app, lambda: snap().counters.tx_frames >= before + 2, "a poll")
        await settled(app)
        for _ in range(SPARK_SAMPLES):
            app.sample_sparklines()
        await settled(app)
        return app.export_screenshot()


def main() -> None:
    os.environ["TZ"] = "UTC"  # the log's times, the same wherever it is made
    time.tzset()
    OUT.write_text(asyncio.run(render()), encoding="utf-8")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
