"""ConsoleFooter: textual's Footer, rebuilt only when the keys it shows change."""

from __future__ import annotations

from typing import Any

from textual import events
from textual.screen import Screen

from ..textual_compat import SteadyFooter

DROP_FIRST = (
    "fast_write",
    "read_once",
    "polling",
    "pick_port",
    "traffic",
    "command_palette",
    "leave",
    "help",
)
"""The keys that give way, in order, on a narrow terminal: every one is in help (?) and
the palette. STOP, arming, the throttle's unlock, the answers and q never do."""


class ConsoleFooter(SteadyFooter):
    """Selecting a servo changes focus; with textual's Footer that rebuilt every key
    (most of the console's CPU per key, and a repaint of the whole footer). This one
    keeps its keys until the set it shows changes (see textual_compat.SteadyFooter), and
    leaves out the keys of DROP_FIRST, in order, where the row is too narrow for all."""

    drop_first = DROP_FIRST
    _width = 0

    def on_resize(self, event: events.Resize) -> None:
        if event.size.width != self._width:
            self._width = event.size.width
            self.refresh(recompose=True)

    def shown_keys(self, screen: Screen[Any]) -> tuple[tuple[str, str, str, bool], ...]:
        palette = screen.app.COMMAND_PALETTE_BINDING
        return tuple(
            (key, binding.action, binding.description, enabled)
            for key, (_, binding, enabled, _) in screen.active_bindings.items()
            if binding.show or key == palette
        )
