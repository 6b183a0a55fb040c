"""The error log refilled at once (a replay's seek: hundreds of entries into an empty log)
holds what writing the entries one by one holds, line for line, with the same height and
scrollbar from the first frame; only the lines the pane shows are rendered at once, the
rest when scrolled to or a few at a time while idle (issue 18: an hour-long capture's
seek spent most of its time rendering the 500 entries the log keeps)."""

from __future__ import annotations

import asyncio
import random
from typing import Any

from textual.app import App, ComposeResult
from tui_support import until

from fap_console.events import ClientEvent, ControlChanged, Problem
from fap_console.state import Control, ErrorKind
from fap_console.tui.textual_compat import screen_text
from fap_console.tui.widgets.errorlog import MAX_LINES, ErrorLog

T0 = 1_700_000_000.0


class LogApp(App[None]):
    pilot: Any

    def compose(self) -> ComposeResult:
        yield ErrorLog(id="log")


WORDS = ("no reply", "servo", "3c 99", "→", "日本語", "×", "0xFD", "read-back", "x" * 30)


def messages(rng: random.Random, n: int) -> list[str]:
    """`n` messages of a few words each (some wide, some long enough to wrap), some of
    them control changes, some the same as the one before (counted on one line)."""
    out: list[str] = []
    for _ in range(n):
        pick = rng.random()
        if pick < 0.15:
            out.append("control")
        elif pick < 0.3 and out:
            out.append(out[-1])
        else:
            out.append(" ".join(rng.choices(WORDS, k=rng.randint(1, 14))))
    return out


def events(messages: list[str]) -> list[ClientEvent]:
    """Problems (a message again in a row counts on one line) and control changes."""
    out: list[ClientEvent] = []
    for i, message in enumerate(messages):
        t = T0 + i * 0.37
        if message == "control":
            out.append(ControlChanged(t, Control.AUTOPILOT, Control.SAFETY_PILOT))
        else:
            out.append(Problem(t, ErrorKind.TIMEOUT, message))
    return out


def lines(log: ErrorLog) -> list[list[tuple[str, object]]]:
    return [[(seg.text, seg.style) for seg in strip] for strip in log.lines]


async def refill_and_compare(app: LogApp, batch: list[ClientEvent]) -> None:
    pilot = app.pilot
    log = app.query_one(ErrorLog)
    log.clear()
    for event in batch:  # one at a time: each entry written as it comes
        log.add_events([event])
    await pilot.pause()
    one_by_one, height = lines(log), log.virtual_size.height
    log.clear()
    log.add_events(batch)  # at once into an empty log: a seek's refill
    assert log.virtual_size.height == height  # the scrollbar is right from the start
    assert log.virtual_size.width <= log.scrollable_content_region.width
    assert log.scroll_y == log.max_scroll_y  # at the newest line already
    await pilot.pause()
    shown = "\n".join(screen_text(app).splitlines())
    assert log.entry_texts[-1][:20] in shown, "the newest entry is on the screen"
    if log.unrendered:
        # Scrolled to the top before the rest is rendered: the oldest lines kept.
        log.scroll_home(animate=False, immediate=True)
        await pilot.pause()
        top = screen_text(app).splitlines()[0][: log.scrollable_content_region.width]
        assert top.rstrip() == "".join(text for text, _ in one_by_one[0]).rstrip(), (
            log.scroll_y,
            log.unrendered,
            [s.text for s in log.lines][:3],
            len(log.lines),
            len(one_by_one),
        )
    await until(pilot, lambda: not log.unrendered, "the rest rendered while idle")
    assert lines(log) == one_by_one
    assert log.virtual_size.height == height
    log.scroll_end(animate=False, immediate=True)  # following the newest line again
    await pilot.pause()
    # A replay's seek: the log again from the batch alone, over what it held.
    log.restart(batch)
    assert log.virtual_size.height == height
    assert log.scroll_y == log.max_scroll_y
    await until(pilot, lambda: not log.unrendered, "the rest rendered while idle")
    assert lines(log) == one_by_one
    await pilot.pause()


def run(*batches: list[ClientEvent], size: tuple[int, int] = (60, 12)) -> None:
    app = LogApp()

    async def main() -> None:
        async with app.run_test(size=size) as pilot:
            app.pilot = pilot
            await pilot.pause()
            for batch in batches:
                await refill_and_compare(app, batch)

    asyncio.run(main())


def test_a_refill_holds_what_writing_one_by_one_holds() -> None:
    rng = random.Random(18)
    run(*(events(messages(rng, rng.randint(2, 90))) for _ in range(30)))


def test_a_refill_of_more_lines_than_kept_keeps_the_newest() -> None:
    # 420 entries, every third of them on two lines: more than MAX_LINES lines in all,
    # so the oldest entry kept is cut part-way, as writing one by one cuts it.
    long = "a message long enough to take two lines of a pane this wide " * 2
    run(events([long if i % 3 == 0 else f"short {i}" for i in range(420)]), size=(80, 24))


def test_the_batch_of_a_seek_renders_only_what_the_pane_shows() -> None:
    app = LogApp()

    async def main() -> None:
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.pause()
            log = app.query_one(ErrorLog)
            log.add_events(events([f"problem {i}" for i in range(MAX_LINES)]))
            rows = log.scrollable_content_region.height
            assert log.virtual_size.height == MAX_LINES
            assert log.unrendered == MAX_LINES - rows

    asyncio.run(main())
