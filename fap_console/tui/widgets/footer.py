"""ConsoleFooter: textual's Footer, rebuilt only when the keys it shows change."""

from __future__ import annotations

from typing import Any

from textual.screen import Screen

from ..textual_compat import SteadyFooter


class ConsoleFooter(SteadyFooter):
    """Selecting a servo changes focus; with textual's Footer that rebuilt every key
    (most of the console's CPU per key, and a repaint of the whole footer). This one
    keeps its keys until the set it shows changes (see textual_compat.SteadyFooter)."""

    def shown_keys(self, screen: Screen[Any]) -> tuple[tuple[str, str, str, bool], ...]:
        palette = screen.app.COMMAND_PALETTE_BINDING
        return tuple(
            (key, binding.action, binding.description, enabled)
            for key, (_, binding, enabled, _) in screen.active_bindings.items()
            if binding.show or key == palette
        )
