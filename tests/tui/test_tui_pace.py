"""The console at its own pace (not STEADY): news on the screen as the client tells it,
the throttled figures on one slow tick, no reading of the client 20 times a second
(issue 19: lighter)."""

from __future__ import annotations

from typing import Any

from textual.pilot import Pilot
from tui_support import armed, badge, drive, fast_app, until

OWN_PACE = {"status_period": 1.0, "readback_hz": 2.0, "spark_hz": 1.0}
"""The console's defaults for its throttles (fast_app would make them STEADY)."""


def test_the_screen_follows_the_client_s_news_without_reading_it_at_every_poll() -> None:
    app = fast_app(**OWN_PACE)

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        client = app.client
        real = client.snapshot
        reads = [0]

        def counted() -> Any:
            reads[0] += 1
            return real()

        client.snapshot = counted  # type: ignore[method-assign]
        rx = real().counters.rx_frames
        await until(pilot, lambda: real().counters.rx_frames >= rx + 40, "20 polls answered")
        # The old 20 Hz timer read it twice a poll (40 times); the slow tick at 2 Hz
        # and the news (none while the board only answers polls) far fewer.
        assert reads[0] < 20, reads[0]
        client.snapshot = real  # type: ignore[method-assign]
        await armed(pilot)  # the arm is news: the badge follows with no timer to wait for
        await pilot.press("space")
        await until(pilot, lambda: badge(app, "arm") == "DISARMED", "DISARMED after STOP")

    drive(app, scenario)
