"""MainScreen: the console's panes live on it; it sends terminals only the cells that changed."""

from __future__ import annotations

from textual.screen import Screen

from ..compositor import CroppingCompositor


class MainScreen(Screen[None]):
    """The default screen, with the cropping compositor (see compositor.py for why)."""

    def __init__(self) -> None:
        super().__init__(id="_default")
        self._compositor = CroppingCompositor()
