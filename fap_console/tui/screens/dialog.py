"""Dialog: a modal screen with its own footer, which lists only the keys that work in it."""

from __future__ import annotations

from typing import ClassVar, TypeVar

from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.screen import ModalScreen
from textual.widgets import Input

from ..widgets.footer import ConsoleFooter

ResultT = TypeVar("ResultT")


class Dialog(ModalScreen[ResultT]):
    """Subclasses compose their box in `compose_dialog`; the footer covers the main one,
    whose keys are blocked while a dialog is open."""

    BINDINGS: ClassVar[list[BindingType]] = [
        # The app takes space before any binding (even in a text field); this one puts
        # STOP first in the dialog's footer, and works when the footer is clicked.
        Binding("space", "app.stop", "STOP"),
    ]

    def compose(self) -> ComposeResult:
        yield from self.compose_dialog()
        yield ConsoleFooter(compact=True, show_command_palette=False)

    def compose_dialog(self) -> ComposeResult:
        """The dialog's own widgets."""
        yield from ()


class InputDialog(Dialog[ResultT]):
    """A dialog with text fields: escape cancels (dismisses with None)."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel")]

    def action_cancel(self) -> None:
        self.dismiss(None)


class DialogInput(Input):
    """A text field in a dialog. Space never types into it: it is STOP (the app takes it
    first), and saying so keeps `space STOP` in the dialog's footer."""

    def check_consume_key(self, key: str, character: str | None) -> bool:
        return key != "space" and super().check_consume_key(key, character)
