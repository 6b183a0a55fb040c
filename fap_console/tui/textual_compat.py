"""Every use of textual's private names, in one place, for the one version they were read from.

The console saves terminal bytes (an SSH link at 9600-baud-era speeds) in ways textual
has no public hook for. Each such saving here was written against textual
`WRITTEN_FOR`; on any other installed version `EXACT` is False and each falls back
to stock textual behaviour (correct, a few more bytes), so an upgrade cannot break
the console silently. tests/tui/test_textual_compat.py fails loudly on a version
change, so that someone re-reads textual's source and moves `WRITTEN_FOR`, and
tests/test_private_textual.py keeps private names out of every other module.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from typing import TYPE_CHECKING, Any

from rich.color import ColorSystem
from rich.console import Console
from rich.control import Control
from textual.app import App, ComposeResult
from textual.screen import Screen
from textual.widget import Widget
from textual.widgets import Footer, RichLog

from .sgr import PenWriter

if TYPE_CHECKING:
    from textual._compositor import ChopsUpdate

WRITTEN_FOR = "8.2.8"
"""The textual release whose source every private use below was read from."""


def _installed_version() -> str:
    """textual's version, from the one `textual-*.dist-info/METADATA` beside its package
    (where pip puts it); `importlib.metadata` (it finds any layout) only if there is not
    exactly one: its import (email, csv, zipfile) cost the replay's first screen 30 ms."""
    import textual

    site = os.path.dirname(os.path.dirname(textual.__file__))
    found = [  # textual-8.2.8.dist-info, not textual-dev-1.0.dist-info
        e.path
        for e in os.scandir(site)
        if e.name.startswith("textual-")
        and e.name.endswith(".dist-info")
        and "-" not in e.name[len("textual-") : -len(".dist-info")]
    ]
    if len(found) == 1:
        with contextlib.suppress(OSError), open(os.path.join(found[0], "METADATA")) as f:
            for line in f:
                if line.startswith("Version:"):
                    return line.split(":", 1)[1].strip()
                if not line.strip():
                    break  # the headers end at the first blank line
    from importlib.metadata import version

    return version("textual")


INSTALLED = _installed_version()
EXACT = INSTALLED == WRITTEN_FOR
"""True: the savings below are on; False: stock textual everywhere."""


# -- the cropping compositor ----------------------------------------------------------
def _cropping_compositor() -> object:
    """textual 8.2.8's `ChopsUpdate.render_segments` (what reaches a real terminal; its
    `__rich_console__` twin is not used) crops each widget's line from the widget's left
    edge to the end of the dirty span (`strip.crop(0, x2 - x)`, a TODO in its source).
    A read-back mark moving at the right end of a slider thus re-sends the whole slider
    line. This compositor starts the crop at the dirty span instead."""
    from textual._compositor import ChopsUpdate, Compositor

    class CroppedChopsUpdate(ChopsUpdate):
        def render_segments(self, console: Console) -> str:
            # Each run through the pen (sgr.py), not `Strip.render`'s whole style and
            # reset around every run; no "\n" between rows as 8.2.8 writes (2 bytes on a
            # pty: every span starts with a cursor move of its own); and a span further
            # along the row the cursor is on moves it forward (`ESC[nC`, 3-5 bytes; a
            # mark's old and new cell on one slider), or not at all when it is already there.
            pen = PenWriter(console._color_system or ColorSystem.TRUECOLOR)
            sequences: list[str] = []
            append = sequences.append
            at: tuple[int, int] | None = None  # the cursor after the last run, if known
            for y, x1, x2 in self.spans:  # x2 is exclusive (Compositor._regions_to_spans)
                row_end = self.chop_ends[y][-1]
                for end, (x, strip) in zip(self.chop_ends[y], self.chops[y].items(), strict=False):
                    if strip is None or x >= x2 or end <= x1:
                        continue
                    start, stop = max(x, x1), min(end, x2)
                    if at is not None and at[0] == y and start >= at[1]:
                        gap = start - at[1]
                        append("" if not gap else "\x1b[C" if gap == 1 else f"\x1b[{gap}C")
                    else:
                        append(Control.move_to(start, y).segment.text)
                    if start != x or stop != end:
                        strip = strip.crop(start - x, stop - x)
                    for text, style, control in strip:
                        if not control:
                            append(pen.run(text, style))
                    right = start + strip.cell_length
                    # On the row's last column a terminal keeps the cursor there, its wrap
                    # pending: where it is then is not worth knowing.
                    at = (y, right) if right < row_end else None
            append(pen.finish())
            return "".join(sequences)

    class CroppingCompositor(Compositor):
        def render_partial_update(self) -> ChopsUpdate | None:
            update = super().render_partial_update()
            if update is None:
                return None
            return CroppedChopsUpdate(update.chops, update.spans, update.chop_ends)

    return CroppingCompositor()


def crop_partial_updates(screen: Screen[Any]) -> bool:
    """Give `screen` the cropping compositor (call from its `__init__`); False (stock
    compositor kept) on another textual version."""
    if not EXACT:
        return False
    screen._compositor = _cropping_compositor()  # type: ignore[assignment]  # a subclass, pinned
    return True


# -- the footer ------------------------------------------------------------------------
class SteadyFooter(Footer):
    """textual 8.2.8's Footer removes and mounts all its keys on every focus change
    (`Footer.bindings_changed`, undocumented), even when the keys shown stay the same.
    Subclasses name the keys they show in `shown_keys`; the footer is rebuilt only when
    those change. On another version: textual's own behaviour."""

    _shown: object = None
    drop_first: tuple[str, ...] = ()
    """Actions whose keys give way first, in this order, when the keys do not fit the
    footer's width (textual crops the row: at 60 columns `? Help` and `q Quit` went)."""

    def shown_keys(self, screen: Screen[Any]) -> object:
        raise NotImplementedError

    def compose(self) -> ComposeResult:
        keys = list(super().compose())
        yield from fit_keys(keys, self.app.size.width, self.drop_first) if EXACT else keys

    def bindings_changed(self, screen: Screen[Any]) -> None:
        if not EXACT:
            super().bindings_changed(screen)
            return
        if not (self.is_attached and screen is self.screen and screen.app.app_focus):
            super().bindings_changed(screen)  # textual's own bookkeeping, no rebuild
            return
        keys = self.shown_keys(screen)
        if keys == self._shown:
            return
        self._shown = keys
        super().bindings_changed(screen)


def fit_keys(keys: list[Widget], width: int, drop_first: tuple[str, ...]) -> list[Widget]:
    """`keys` (8.2.8's FooterKey widgets, undocumented) less those `drop_first` names, one
    action at a time, until they fit `width` cells (a compact footer: `key description`
    and a gap each; the command palette's key docked right behind a one-cell rule)."""

    def cells(key: Widget) -> int:
        text = str(getattr(key, "key_display", ""))
        description = str(getattr(key, "description", ""))
        # A gap after each key; the palette's, docked right, has its rule instead.
        return len(text) + (1 + len(description) if description else 0) + 1

    def action(key: Widget) -> str:
        return str(getattr(key, "action", "")).rsplit(".", 1)[-1]

    kept = list(keys)
    for name in drop_first:
        if sum(cells(k) for k in kept) <= width:
            break
        kept = [k for k in kept if action(k) != name]
    return kept


# -- RichLog ---------------------------------------------------------------------------
def can_edit_lines(log: RichLog) -> bool:
    """Whether `log.lines` may be edited in place (then `forget_rendered_lines`). RichLog
    caches each line it rendered (8.2.8: `_line_cache`); no public call drops it. False:
    the caller rebuilds the log through `clear()` and `write()` instead."""
    return EXACT and callable(getattr(getattr(log, "_line_cache", None), "clear", None))


def forget_rendered_lines(log: RichLog) -> None:
    """After editing `log.lines` in place: drop RichLog's cache of rendered lines."""
    log._line_cache.clear()


# -- unhandled exceptions -----------------------------------------------------------------
class UnhandledExceptionHook(App[None]):
    """textual 8.2.8 sends every exception a render, action, timer or message handler lets
    out to `App._handle_exception` (undocumented) before it tears the app down; no public
    hook sees them all. Subclasses get them in `on_unhandled_exception`. This stays on
    whatever the version (losing it would lose the failsafe on a crash); the version test
    in tests/tui/test_textual_compat.py makes an upgrade re-read it."""

    def on_unhandled_exception(self, error: Exception) -> None:
        raise NotImplementedError

    def _handle_exception(self, error: Exception) -> None:
        self.on_unhandled_exception(error)


def keep_for_run_test(app: App[Any], error: BaseException) -> None:
    """textual 8.2.8's `run_test` re-raises `App._exception` when the test ends: set it,
    so a pilot test still sees a bug the console contained."""
    if getattr(app, "_exception", None) is None and isinstance(error, Exception):
        app._exception = error
        app._exception_event.set()


# -- for tests: is a repaint still on its way to the terminal? ---------------------------
def repaint_pending(screen: Screen[Any]) -> bool | None:
    """True while `screen` has a layout, repaint or dirty region not yet written to the
    terminal; None (unknown) on another textual version."""
    if not EXACT:
        return None
    return bool(
        screen._layout_required
        or screen._repaint_required
        or screen._dirty_widgets
        or screen._compositor._dirty_regions
    )


def one_shot_timer_pending(screen: Screen[Any]) -> bool | None:
    """True while a one-shot timer (`set_timer`) of `screen`, a widget on it or the app has
    not fired yet: textual's command palette changes its list 0.5 s after a search ("No
    matches found"), and the app lays a resized terminal out 1/120 s after the Resize (its
    own timer: a loaded machine checked the screen before it fired), so a screen with
    nothing to repaint can still be about to change. None (unknown) on another textual
    version."""
    if not EXACT:
        return None
    return any(
        timer._repeat == 0 and timer._task is not None and not timer._task.done()
        for node in (screen.app, *screen.walk_children(with_self=True))
        for timer in node._timers
    )


# -- for pilot tests: key presses without waiting for an idle process --------------------
IDLE_WINDOW = 0.005
"""Seconds of sleep that count as idle inside `short_idle_waits` unless all of it was CPU."""


@contextlib.contextmanager
def short_idle_waits(window: float = IDLE_WINDOW) -> Iterator[None]:
    """Inside the block, `Pilot.press` stops waiting ~100 ms a key for the process to idle.

    textual 8.2.8's pilot waits twice per key until the process looks idle
    (`textual._wait`: under 1 ms of CPU in a 20 ms sleep, for up to 1 s). A running
    console never is (its link thread polls, the emulator answers, the screen refreshes
    at 20 Hz), so 7 key presses took 0.7-1.2 s. Here a `window`-second sleep counts as
    idle unless the process was busy all of it. Nothing may rely on the wait: pilot
    tests wait on state (`fap_console.testing`). Restored on leaving; on another textual
    version: stock waits."""
    if not EXACT:
        yield
        return
    import textual._wait as wait

    saved = wait.SLEEP_GRANULARITY, wait.SLEEP_IDLE
    wait.SLEEP_GRANULARITY = wait.SLEEP_IDLE = window
    try:
        yield
    finally:
        wait.SLEEP_GRANULARITY, wait.SLEEP_IDLE = saved


def idle_waits() -> tuple[float, float] | None:
    """textual's idle-wait settings now (sleep, idle CPU), for tests; None on another version."""
    if not EXACT:
        return None
    import textual._wait as wait

    return wait.SLEEP_GRANULARITY, wait.SLEEP_IDLE


def screen_text(app: App[Any]) -> str:
    """The running app's screen as plain text, one line per row (what a person would read).

    textual 8.2.8's `App.export_screenshot` renders `screen._compositor.render_update(full=
    True, ...)` into a recording rich Console and exports SVG; no public call gives the
    text. This renders the same and exports text. Another textual version: NotImplementedError
    (nothing stock to fall back to; the pin is exact)."""
    if not EXACT:
        raise NotImplementedError(
            f"screen_text reads textual {WRITTEN_FOR}'s compositor; "
            f"textual {INSTALLED} is installed"
        )
    import io

    width, height = app.size
    console = Console(
        width=width,
        height=height,
        file=io.StringIO(),
        record=True,
        force_terminal=True,
        color_system=None,
        legacy_windows=False,
        safe_box=False,
    )
    console.print(
        app.screen._compositor.render_update(full=True, screen_stack=app._background_screens)
    )
    return console.export_text(styles=False)
