"""ArmConfirm: arming moves real servos, so it waits for a deliberate `y`."""

from __future__ import annotations

from typing import ClassVar

from textual import events
from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Vertical
from textual.widgets import Static

from ...config import ConsoleConfig
from .dialog import Dialog


def arm_question(config: ConsoleConfig) -> str:
    moves = ", ".join(f"{s.name} {s.failsafe}" for s in config.servos)
    return (
        "ARM? The servos go to their failsafe values first:\n"
        f"{moves}.\n\n"
        "Press y to arm. Any other key cancels."
    )


class ArmConfirm(Dialog[bool]):
    """Dismisses with True on `y` or `Y`, False on any other key (space still STOPs)."""

    BINDINGS: ClassVar[list[BindingType]] = [
        # What the footer shows; `on_key` answers every key the same way.
        Binding("y", "answer(True)", "Arm"),
        Binding("escape", "answer(False)", "Cancel (any other key)"),
    ]

    def __init__(self, config: ConsoleConfig) -> None:
        super().__init__()
        self._config = config
        self._answered = False

    def compose_dialog(self) -> ComposeResult:
        with Vertical(id="arm-box") as box:
            box.border_title = "Arm"
            yield Static(arm_question(self._config), markup=False)

    def on_key(self, event: events.Key) -> None:
        event.stop()
        event.prevent_default()
        # Capital Y too (caps lock, a shifted key): still a deliberate yes.
        self.action_answer(event.key in ("y", "Y") or event.character in ("y", "Y"))

    def action_answer(self, yes: bool) -> None:
        if not self._answered:  # keys typed ahead while the dialog closes answer nothing
            self._answered = True
            self.dismiss(yes)
