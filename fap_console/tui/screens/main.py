"""MainScreen: the console's panes live on it; it sends terminals only the cells that changed."""

from __future__ import annotations

from textual import events
from textual.screen import Screen
from textual.widgets import Footer

from ..textual_compat import crop_partial_updates


class MainScreen(Screen[None]):
    """The default screen, with the cropping compositor (see textual_compat for why)."""

    def __init__(self) -> None:
        super().__init__(id="_default")
        crop_partial_updates(self)

    def on_screen_suspend(self, event: events.ScreenSuspend) -> None:
        # Under a dialog or the palette the main keys do not work: do not list them.
        # (Hidden, not removed: the layout behind the dialog stays put.)
        for footer in self.query(Footer):
            footer.styles.visibility = "hidden"

    def on_screen_resume(self, event: events.ScreenResume) -> None:
        for footer in self.query(Footer):
            footer.styles.visibility = "visible"
