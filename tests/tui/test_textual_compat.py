"""The textual internals the console relies on (fap_console/tui/textual_compat.py)."""

from __future__ import annotations

import asyncio
from importlib.metadata import version

from tui_support import drive, fast_app, until

from fap_console.tui import textual_compat


def test_textual_is_the_version_the_compat_module_was_written_for() -> None:
    """Fails on any textual upgrade, on purpose: re-read textual's source for every use in
    textual_compat.py, then move WRITTEN_FOR. Until then the console runs on stock
    textual behaviour (EXACT is False), correct but heavier on the terminal."""
    assert version("textual") == textual_compat.WRITTEN_FOR, (
        f"textual {version('textual')} installed; textual_compat.py was written for "
        f"{textual_compat.WRITTEN_FOR}: check each private use there, then update it"
    )
    assert textual_compat.EXACT


def test_the_private_names_used_still_exist() -> None:
    from textual._compositor import ChopsUpdate, Compositor
    from textual.widgets import RichLog

    assert callable(ChopsUpdate.render_segments)
    assert callable(Compositor.render_partial_update)
    log = RichLog()
    assert callable(log._line_cache.clear)
    assert textual_compat.can_edit_lines(log)


def test_on_another_version_everything_falls_back_to_stock(monkeypatch) -> None:
    """EXACT False: no cropping compositor, a stock footer, the log rebuilt rather than
    edited; the console still runs and shows its state."""
    monkeypatch.setattr(textual_compat, "EXACT", False)
    app = fast_app()

    async def scenario(pilot) -> None:
        from textual._compositor import Compositor

        assert type(app.screen._compositor) is Compositor
        assert not textual_compat.can_edit_lines(app.query_one("#log"))
        app.note("same")
        app.note("same")
        await pilot.pause()
        shown = "\n".join(strip.text for strip in app.query_one("#log").lines)
        assert shown.count("same") == 1 and "same (×2)" in shown  # rebuilt, counted
        assert textual_compat.repaint_pending(app.screen) is None

    drive(app, scenario)


def test_a_resize_not_laid_out_yet_counts_as_pending() -> None:
    """textual lays a resized terminal out on the app's own 1/120 s timer; until it fires
    the screen has nothing to repaint, and a check then (tests/tui/replay.py's `settle`, on
    a loaded machine) took the old layout for the new one."""
    from textual.events import Resize
    from textual.geometry import Size

    app = fast_app()

    async def scenario(pilot) -> None:
        # Start-up's own one-shot timers (a held-back refresh) fired first.
        pending = textual_compat.one_shot_timer_pending
        await until(pilot, lambda: not pending(app.screen), "start-up's timers fired")
        size = Size(70, 20)
        app.post_message(Resize(size, size))
        for _ in range(1000):  # the loop's turns only: the timer fires in 8 ms
            await asyncio.sleep(0)
            if textual_compat.one_shot_timer_pending(app.screen):
                break
        assert textual_compat.one_shot_timer_pending(app.screen)
        await until(
            pilot,
            lambda: not textual_compat.one_shot_timer_pending(app.screen),
            "the resize laid out",
        )

    drive(app, scenario)
