"""The README's headless pilot test, exactly as users will copy it."""

import asyncio

from fap_console.tui.app import create_app


def test_arm_then_nudge_the_rudder():
    async def scenario():
        app = create_app(emulator="baud=0", record=False)  # built-in emulator, no capture
        async with app.run_test() as pilot:
            await app.wait_until(lambda s: s.link == "CONNECTED")
            await pilot.press("a", "y")  # arm, and confirm
            await pilot.press("right")  # rudder 128 -> 129
            await app.wait_until(lambda s: s.servos[0].acknowledged == 129)
            assert app.session.board().commanded[0] == 129

    asyncio.run(scenario())
