"""Pilot-test key presses: seconds per `pilot.press` on the console, stock textual vs the plugin's.

Run: python bench/pilot_keys.py [--presses N] [--rounds R]   (about 10 s)

The console on an unpaced emulated board (the `fap_console` fixture's set-up),
armed, takes N x shift+right, R times, with textual's idle wait as it ships and
inside `textual_compat.short_idle_waits` (what `PilotConsole.run` and the
`fap_fast_keys` fixture use). The yardstick is the console's own screen refresh
(1/20 s): a press needs no longer than one refresh for its effect to be on the
screen, so the ratio is refresh period / median seconds per press (>= 1: a press
costs no more than a refresh).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import statistics
import time

from report import emit, table

import emulator
from fap_console.link.ports import register_emulator
from fap_console.testing import open_console
from fap_console.tui.app import REFRESH_HZ
from fap_console.tui.textual_compat import short_idle_waits


def _per_press(presses: int, fast: bool) -> float:
    register_emulator()
    name = f"bench-keys-{fast}-{time.monotonic_ns()}"
    board = emulator.get_board(name)
    console = open_console(board)
    took: list[float] = []

    async def main() -> None:
        waits = short_idle_waits() if fast else contextlib.nullcontext()
        with waits:
            async with console.app.run_test(size=(80, 24)) as pilot:
                await console.wait_until(lambda s: s.link == "CONNECTED")
                await pilot.press("a")
                await console.asked()
                await pilot.press("y")
                await console.wait_until(lambda s: s.arm == "ARMED")
                start = time.perf_counter()
                for _ in range(presses):
                    await pilot.press("shift+right")
                took.append((time.perf_counter() - start) / presses)

    try:
        asyncio.run(main())
    finally:
        emulator.forget_board(name)
    return took[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--presses", type=int, default=7)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    refresh = 1 / REFRESH_HZ
    rows = []
    ratios = {}
    for label, fast in (("stock textual", False), ("short_idle_waits", True)):
        runs = [_per_press(args.presses, fast) for _ in range(args.rounds)]
        median = statistics.median(runs)
        ratios[label] = refresh / median
        rows.append(
            (label, median * 1000, max(runs) * 1000, median * args.presses, refresh / median)
        )
    table(
        f"pilot.press on the console ({args.presses} x shift+right, {args.rounds} rounds)",
        (
            "idle wait",
            "ms/press (median)",
            "ms/press (worst)",
            f"s for {args.presses}",
            "refresh/press",
        ),
        rows,
    )
    emit(
        "pilot_keys",
        ratios,
        speedup=round(ratios["short_idle_waits"] / ratios["stock textual"], 2),
        presses=args.presses,
        rounds=args.rounds,
    )


if __name__ == "__main__":
    main()
