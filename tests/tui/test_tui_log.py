"""The log pane: the newest entry stays in view, and lines wrap at the pane's current width."""

from __future__ import annotations

from typing import Any

from textual.pilot import Pilot
from tui_support import badge, drive, fast_app, until

from fap_console.tui.textual_compat import screen_text
from fap_console.tui.widgets.errorlog import ErrorLog
from fap_console.tui.widgets.traffic import TrafficPane


def newest_in_view(log: ErrorLog) -> bool:
    """The pane has a size, the last line is on screen, and the log does overflow."""
    height = log.scrollable_content_region.height
    return bool(height) and log.max_scroll_y > 0 and log.scroll_y >= log.max_scroll_y


def test_the_newest_entry_stays_in_view_when_the_log_shrinks() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        log = app.query_one(ErrorLog)
        await pilot.press(*"f" * 8)  # one note each: fast write on, off, on, ...
        height = log.scrollable_content_region.height
        await until(pilot, lambda: len(log.entry_texts) >= 9, "nine entries")
        assert len(log.lines) <= height, "the test needs a log that fits before it shrinks"
        await pilot.press("t")  # the traffic pane takes half the room
        await until(pilot, lambda: log.scrollable_content_region.height < height, "a smaller log")
        await until(pilot, lambda: newest_in_view(log), "the newest entry in view")
        await pilot.press("t")
        await pilot.resize_terminal(80, 18)
        await until(pilot, lambda: newest_in_view(log), "the newest entry in view after a resize")

    # 30 rows: the log holds its nine notes with room for the latency advice's three lines
    # (a loaded machine's round trips are slow, and the console says so); at 24 it did not.
    drive(app, scenario, size=(80, 30))


def test_lines_wrapped_in_a_narrow_log_unwrap_when_it_widens() -> None:
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        log, traffic = app.query_one(ErrorLog), app.query_one(TrafficPane)
        await pilot.press("t")  # at 120 columns: beside the log, which gets half the width
        await until(pilot, lambda: traffic.display and log.size.width < 70, "a narrow log")
        # Judged on the note's own lines: other entries may come and wrap meanwhile (a
        # loaded machine's round trips are slow, and the console says so, at length).
        note = "a console note long enough to need two lines in a log half the screen wide"

        def on_one_line() -> bool:
            return any(note in line.text for line in log.lines)

        def wrapped() -> bool:
            tail = any(line.text.rstrip().endswith("half the screen wide") for line in log.lines)
            return tail and not on_one_line()

        app.note(note)
        await until(pilot, wrapped, "the note wrapped")
        await pilot.press("t")
        await until(pilot, on_one_line, "the note on one line again")

    drive(app, scenario, size=(120, 40))


def log_rows(app: Any, log: ErrorLog) -> list[str]:
    """What the log pane's text area shows, row by row (the scrollbar's column left out)."""
    region = log.scrollable_content_region
    rows = screen_text(app).splitlines()[region.y : region.bottom]
    return [row[region.x : region.right] for row in rows]


def test_a_line_as_wide_as_the_pane_wraps_once_the_scrollbar_takes_a_column() -> None:
    # Issue 20's audit: the scrollbar shows after the log's last resize; lines kept
    # wrapping at the width without it and each one's last character sat under the bar
    # (`…/2026-12-21T14-10-36Z_fapemu-console-1` then ` report.md`: the `/` gone).
    app = fast_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
        log = app.query_one(ErrorLog)
        await pilot.pause()
        width = log.scrollable_content_region.width
        assert not log.show_vertical_scrollbar, "the test needs a log that fits at first"

        def path(name: str) -> str:
            # `12:00:00.123 ` and the path: exactly as wide as the pane without its bar.
            head = f"report: /tmp/{name}/"
            return head + "x" * (width - len(head) - 13 - len("report.md")) + "report.md"

        before = path("before")
        app.note(before)  # fits on one line while there is no scrollbar
        n = 0
        while not log.show_vertical_scrollbar:
            n += 1
            app.note(f"short note {n}")
            await pilot.pause()
        after = path("after")
        app.note(after)
        await until(pilot, lambda: log.caught_up, "the log at its newest line")
        await pilot.pause()
        assert log.scrollable_content_region.width < width
        shown = "".join(row.strip() for row in log_rows(app, log))
        assert after.replace(" ", "") in shown.replace(" ", ""), log_rows(app, log)
        log.scroll_home(animate=False, immediate=True)
        await until(pilot, lambda: log.scroll_y == 0 and not log.unrendered, "at the top")
        await pilot.pause()
        shown = "".join(row.strip() for row in log_rows(app, log))
        assert before.replace(" ", "") in shown.replace(" ", ""), log_rows(app, log)

    drive(app, scenario, size=(80, 24))
