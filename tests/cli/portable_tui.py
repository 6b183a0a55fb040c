"""The TUI under a headless pilot: arm, move servo 1, STOP (run by test_portable.py in a
Python without SIGHUP, SIGQUIT and the POSIX-only modules). Prints one JSON line."""

from __future__ import annotations

import asyncio
import json
import time

from fap_console.state import ArmState, LinkState
from fap_console.testing import asked
from fap_console.tui.app import create_app


async def until(pilot, condition, what: str, timeout: float = 10.0) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        await pilot.pause(0.01)


async def main() -> dict[str, object]:
    app = create_app("fapemu://?baud=0", record=False)
    seen: dict[str, object] = {}
    async with app.run_test(size=(80, 24)) as pilot:
        snap = app.client.snapshot
        await until(pilot, lambda: snap().link is LinkState.CONNECTED, "CONNECTED")
        await pilot.press("a")
        await asked(app)
        await pilot.press("y")
        await until(pilot, lambda: snap().arm is ArmState.ARMED, "ARMED")
        failsafe = snap().servos[0].failsafe
        await until(pilot, lambda: snap().servos[0].acknowledged == failsafe, "failsafe echoed")
        await pilot.press("right")
        await until(pilot, lambda: snap().servos[0].acknowledged == failsafe + 1, "moved")
        seen["moved"] = snap().servos[0].acknowledged
        await pilot.press("space")
        await until(pilot, lambda: snap().arm is ArmState.DISARMED, "DISARMED")
        await until(pilot, lambda: snap().servos[0].acknowledged == failsafe, "STOP echoed")
        seen["after_stop"] = snap().servos[0].acknowledged
        seen["failsafe"] = failsafe
        await pilot.press("q")
    return seen


print(json.dumps(asyncio.run(main())))
