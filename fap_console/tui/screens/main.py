"""MainScreen: the console's panes live on it; it sends terminals only the cells that changed."""

from __future__ import annotations

from textual import events
from textual.screen import Screen
from textual.widgets import Footer, Static

from ..textual_compat import crop_partial_updates

MIN_WIDTH = 40
"""Columns the panes need: a servo row (name, a 5-cell track, value, angle) and the
link, control and arm words side by side (the EMULATOR badge and port go below 60)."""
MIN_HEIGHT = 15
"""Rows the panes need: mode bar 2, servos 5, read-backs 5, the log's counts 1,
status 1, footer 1. Below it (or MIN_WIDTH) only the mode bar and a line saying so."""
CRAMPED_WIDTH = 60
"""Below this many columns the mode bar shows only the link, control and arm words."""


def too_small_text(
    width: int, height: int, min_width: int = MIN_WIDTH, min_height: int = MIN_HEIGHT
) -> str:
    return f"terminal too small: {width}x{height}, needs at least {min_width}x{min_height}"


class TooSmall(Static):
    """The line shown instead of the panes when the terminal cannot hold them. STOP
    (space) and q work all the same; the keys that move or arm do nothing there (the app
    refuses them: nothing they would act on is on the screen)."""


class MainScreen(Screen[None]):
    """The default screen, with the cropping compositor (see textual_compat for why).
    The mode bar is docked at the top: never scrolled away, at any size."""

    DEFAULT_CSS = """
    MainScreen { overflow: hidden hidden; }
    """

    def __init__(self) -> None:
        super().__init__(id="_default")
        crop_partial_updates(self)

    def on_resize(self, event: events.Resize) -> None:
        width, height = event.size
        small = width < MIN_WIDTH or height < MIN_HEIGHT
        self.set_class(width < CRAMPED_WIDTH, "-cramped")
        if small != self.has_class("-too-small"):
            self.set_class(small, "-too-small")
            self.app.refresh_bindings()  # the footer: only what acts at this size
        for line in self.query(TooSmall):
            line.update(too_small_text(width, height) + " (space STOPs, q quits)")
        if not small and self.focused is None:
            from ..widgets.slider import ServoSlider

            sliders = self.query(ServoSlider)
            if sliders:
                sliders.first().focus()

    def on_screen_suspend(self, event: events.ScreenSuspend) -> None:
        # Under a dialog or the palette the main keys do not work: do not list them.
        # (Hidden, not removed: the layout behind the dialog stays put.)
        for footer in self.query(Footer):
            footer.styles.visibility = "hidden"

    def on_screen_resume(self, event: events.ScreenResume) -> None:
        for footer in self.query(Footer):
            footer.styles.visibility = "visible"
