"""ArmConfirm and UnlockConfirm: arming moves real servos and unlocking lets a key run the
motor, so each waits for a deliberate `y`."""

from __future__ import annotations

import time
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


TYPED_AHEAD = "A key typed before this question answered nothing."


class ArmConfirm(Dialog[bool]):
    """Dismisses with True on `y` or `Y`, False on any other key (space still STOPs).

    Only a key typed after the question is asked answers it: `ay` in one burst (a quick
    typist over SSH, keys held by a loaded machine) reached the dialog as a `y` nobody had
    read the question for, and armed. A key typed ahead (its event made before the dialog
    mounted) answers nothing, and the dialog says so; the headless pre-flight flushes the
    terminal's input before each question for the same reason."""

    BINDINGS: ClassVar[list[BindingType]] = [
        # What the footer shows; `on_key` answers every key the same way.
        Binding("y", "answer(True)", "Arm"),
        Binding("escape", "answer(False)", "Cancel (any other key)"),
    ]

    def __init__(self, config: ConsoleConfig) -> None:
        super().__init__()
        self._config = config
        self._answered = False
        # Until mounted, every key was typed before the question could be read.
        self._asked_at = float("inf")
        self._typed_ahead = False

    def on_mount(self) -> None:
        # The clock textual stamps its events with (monotonic, outside Windows).
        self._asked_at = time.monotonic()
        if self._typed_ahead:
            self._say_typed_ahead()

    def compose_dialog(self) -> ComposeResult:
        with Vertical(id="arm-box") as box:
            box.border_title = "Arm"
            yield Static(arm_question(self._config), markup=False)

    def type_ahead(self, event: events.Key) -> bool:
        """True if `event` was typed before the question was asked: it answers nothing,
        and the question says so once it is on the screen. Such a key may reach the app
        twice: as it arrives, and as it comes back up from the widget it was sent to
        (where a binding of this dialog's would answer it)."""
        if event.time >= self._asked_at:
            return False
        self._typed_ahead = True
        if self.is_mounted:
            self._say_typed_ahead()
        return True

    def on_key(self, event: events.Key) -> None:
        event.stop()
        event.prevent_default()
        if not self.type_ahead(event):
            # Capital Y too (caps lock, a shifted key): still a deliberate yes.
            self.action_answer(event.key in ("y", "Y") or event.character in ("y", "Y"))

    def _say_typed_ahead(self) -> None:
        box = self.query_one("#arm-box", Vertical)
        if not box.query("#typed-ahead"):
            box.mount(Static(TYPED_AHEAD, id="typed-ahead", markup=False))

    def action_answer(self, yes: bool) -> None:
        if not self._answered:  # keys typed ahead while the dialog closes answer nothing
            self._answered = True
            self.dismiss(yes)


def unlock_question(config: ConsoleConfig, motors: tuple[int, ...]) -> str:
    named = ", ".join(
        f"servo {n} ({config.servos[n - 1].name}, failsafe {config.servos[n - 1].failsafe})"
        for n in motors
    )
    return (
        f"UNLOCK {named}?\n"
        "A motor: once unlocked, its keys run it (end is full power).\n"
        "It locks again on STOP and when DISARMED.\n\n"
        "Press y to unlock. Any other key keeps it LOCKED."
    )


class UnlockConfirm(ArmConfirm):
    """The throttle's own yes, once armed: True on `y` or `Y`, False on any other key."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("y", "answer(True)", "Unlock"),
        Binding("escape", "answer(False)", "Keep it LOCKED (any other key)"),
    ]

    def __init__(self, config: ConsoleConfig, motors: tuple[int, ...]) -> None:
        super().__init__(config)
        self._motors = motors

    def compose_dialog(self) -> ComposeResult:
        with Vertical(id="arm-box") as box:
            box.border_title = "Unlock the throttle"
            yield Static(unlock_question(self._config, self._motors), markup=False)


class SwitchConfirm(ArmConfirm):
    """Another port while ARMED: True on `y` (this port STOPs first), False on any other key."""

    BINDINGS: ClassVar[list[BindingType]] = [
        Binding("y", "answer(True)", "STOP, pick a port"),
        Binding("escape", "answer(False)", "Stay (any other key)"),
    ]

    def __init__(self, config: ConsoleConfig, port: str) -> None:
        super().__init__(config)
        self._port = port

    def compose_dialog(self) -> ComposeResult:
        with Vertical(id="arm-box") as box:
            box.border_title = "Another port"
            yield Static(
                f"ARMED on {self._port}.\n"
                "Another port STOPs this one first: the failsafe values, then\n"
                "DISARMED, and the log says how it went.\n\n"
                "Press y to STOP and pick a port. Any other key stays.",
                markup=False,
            )
