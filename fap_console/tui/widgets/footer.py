"""ConsoleFooter: textual's Footer, rebuilt only when the keys it shows change."""

from __future__ import annotations

from textual.screen import Screen
from textual.widgets import Footer


class ConsoleFooter(Footer):
    """textual 8.2.8's Footer removes and mounts all its keys on every focus change, even
    when the keys shown stay the same; selecting a servo did that each time (most of the
    console's CPU per key, and a repaint of the whole footer). This one keeps its keys
    until the shown set changes."""

    _shown: tuple[tuple[str, str, str, bool], ...] | None = None

    @staticmethod
    def _keys(screen: Screen) -> tuple[tuple[str, str, str, bool], ...]:
        palette = screen.app.COMMAND_PALETTE_BINDING
        return tuple(
            (key, binding.action, binding.description, enabled)
            for key, (_, binding, enabled, _) in screen.active_bindings.items()
            if binding.show or key == palette
        )

    def bindings_changed(self, screen: Screen) -> None:
        if not (self.is_attached and screen is self.screen and screen.app.app_focus):
            super().bindings_changed(screen)  # textual's own bookkeeping, no rebuild
            return
        keys = self._keys(screen)
        if keys == self._shown:
            return
        self._shown = keys
        super().bindings_changed(screen)
