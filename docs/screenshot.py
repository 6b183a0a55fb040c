"""Regenerate docs/screenshot.svg: the console armed on the built-in emulator, at 80x24.

Run from the repository root: `python docs/screenshot.py`. Look at the result before you
commit it (`rsvg-convert -o /tmp/x.png docs/screenshot.svg`).
"""

from __future__ import annotations

import asyncio
from pathlib import Path

from fap_console.tui.app import create_app

OUT = Path(__file__).with_name("screenshot.svg")


async def main() -> None:
    app = create_app(emulator="rc=90,160,40,128", record=False)
    async with app.run_test(size=(80, 24)) as pilot:
        snap = app.client.snapshot
        while snap().link != "CONNECTED":
            await pilot.pause(0.05)
        await pilot.press("a", "y")
        while snap().arm != "ARMED":
            await pilot.pause(0.05)
        await pilot.press("shift+right", "shift+right", "down", "shift+left", "3")
        await pilot.press(*["shift+right"] * 5, "t")
        while snap().servos[2].acknowledged != 80:
            await pilot.pause(0.05)
        await pilot.pause(2.0)  # let the sparklines and round-trip figures fill in
        app.save_screenshot(str(OUT.name), str(OUT.parent))
    print(f"wrote {OUT}")


if __name__ == "__main__":
    asyncio.run(main())
