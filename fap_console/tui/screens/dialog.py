"""Dialog: a modal screen with its own footer, which lists only the keys that work in it."""

from __future__ import annotations

import math
from typing import Any, ClassVar, TypeVar

from textual import events
from textual.app import App, ComposeResult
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

    opened_after: float = -math.inf
    """When the key that opened this dialog was typed (textual's event clock), set as it is
    pushed: a key typed before it was the screen's below (see `typed_before_it`)."""

    def compose(self) -> ComposeResult:
        yield from self.compose_dialog()
        yield ConsoleFooter(compact=True, show_command_palette=False)

    def compose_dialog(self) -> ComposeResult:
        """The dialog's own widgets."""
        yield from ()

    def type_ahead(self, event: events.Key) -> bool:
        """True if the dialog takes `event`, a key typed before it was ready for keys, in
        its own way (the app asks before it dispatches a key); here: it takes none."""
        return False

    def keys_after(self) -> list[events.Key]:
        """The keys it held that were typed after its answer, for the screen below (the
        app takes them as the dialog closes, and hands them on in order); here: none."""
        return []


class InputDialog(Dialog[ResultT]):
    """A dialog with text fields: escape cancels (dismisses with None)."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel")]

    def action_cancel(self) -> None:
        self.dismiss(None)


class FieldDialog(InputDialog[ResultT]):
    """An input dialog with one text field, which takes the keys from the start and
    hands on the keys typed after its Enter.

    Keys typed before the field has focus go into that field, in order. The dialog
    is on the screen stack (and may be drawn) before the field is mounted and focused; a
    key the app dispatched in between reached no field and was lost, and focus arriving
    between two keys of one burst split them over two queues, out of order. Over a slow
    SSH link, or on a loaded machine, `99` and Enter come in one burst: the value entry
    stayed open and empty. So the app hands such keys to `type_ahead` in its own loop, in
    the order typed, and the field takes them and the focus in one step (`on_mount`).

    Keys typed after an Enter (`1=99`, Enter, `2=77`, Enter in one burst) are held until
    the Enter is answered: the dialog closes and they go to the screen below, in order
    (`keys_after`), or the value is refused and they go on into the field. Dispatched as
    they came, they reached the field of a dialog about to close, and were lost."""

    AUTO_FOCUS = None  # the field takes focus in on_mount, with the keys typed ahead

    def __init__(self) -> None:
        super().__init__()
        self._ahead: list[events.Key] | None = []
        """Keys held for the field; None once it has focus and takes them itself."""
        self._after: list[events.Key] | None = None
        """Keys typed after an Enter not answered yet; None when none is waiting."""

    def answer(self, text: str) -> ResultT:
        """What the dialog closes with for `text`; ValueError (its one line shown under
        the field) if `text` answers nothing."""
        raise NotImplementedError

    def refused(self, reason: str) -> None:
        """Show why the text typed answers nothing; the dialog stays open."""

    def type_ahead(self, event: events.Key) -> bool:
        """Hold `event` if it was typed after an Enter not answered yet, or for the field
        if the field has no focus yet; True if held.

        For the field: text, backspace and Enter; anything else (escape, STOP's space)
        goes on as usual. After an Enter: every key but STOP (the app takes that first)."""
        # A key forwarded already is on its way to a widget: not the app's to hand on.
        if event.is_forwarded:
            return False
        if self._after is not None:
            self._after.append(event)
            return True
        held = self._ahead
        if held is None:
            # Only an Enter the field takes is answered: one that reaches no field (focus
            # moved off it) would hold every later key for good.
            if event.key == "enter" and isinstance(self.focused, DialogInput):
                self._after = []  # it goes on to the field; what follows waits its answer
            return False
        if event.key in ("enter", "backspace") or (event.is_printable and event.key != "space"):
            held.append(event)
            if event.key == "enter":
                self._after = []
            return True
        return False

    def keys_after(self) -> list[events.Key]:
        keys, self._after = self._after or [], None
        return keys

    async def on_mount(self) -> None:
        held, self._ahead = self._ahead or [], None
        field = self.query(DialogInput).first()
        # No await before the focus: the keys held and the focus change hands in one
        # step, so every later key reaches the field after the ones held (an Enter held
        # is the last: `type_ahead` holds what follows it as typed after it).
        _type(field, held)
        self.set_focus(field)
        if held and held[-1].key == "enter":
            await field.action_submit()

    async def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        try:
            result = self.answer(event.value)
        except ValueError as error:
            self.refused(str(error))
            await self._go_on(self.keys_after())
            return
        self.dismiss(result)

    async def _go_on(self, after: list[events.Key]) -> None:
        """The keys typed after an Enter that was refused: the field's, as if typed
        there, up to the next Enter (which submits again) or escape (which cancels); what
        follows that is typed after it."""
        end = next((i for i, key in enumerate(after) if key.key in ("enter", "escape")), None)
        field = self.query(DialogInput).first()
        _type(field, after if end is None else after[:end])
        if end is None:
            return
        self._after = after[end + 1 :]
        if after[end].key == "escape":
            self.action_cancel()
        else:
            await field.action_submit()


def _type(field: Input, keys: list[events.Key]) -> None:
    """Type `keys` into `field` as its own key handling would: text, and backspace;
    nothing else (an Enter or escape among them is the caller's)."""
    text = field.value
    for key in keys:
        if key.key == "backspace":
            text = text[:-1]
        elif key.is_printable and key.character is not None and key.key != "space":
            text += key.character
    field.value = text
    field.cursor_position = len(text)


class DialogInput(Input):
    """A text field in a dialog. Space never types into it: it is STOP (the app takes it
    first), and saying so keeps `space STOP` in the dialog's footer."""

    def check_consume_key(self, key: str, character: str | None) -> bool:
        return key != "space" and super().check_consume_key(key, character)


def typed_before_it(app: App[Any], event: events.Event) -> bool:
    """True if `event` is a key typed before the key that opened the dialog on top of
    `app`'s screens: the screen below's, overtaken on its way. A key a screen has no
    priority binding for goes to the focused widget through a queue of its own, while a
    priority binding runs at once, so in a burst such as `m1=` (a fast typist, an SSH
    link delivering keys together) `=` opened the value entry before `m` reached the
    servo pane: `m` then went into the value's field, lost."""
    if not isinstance(event, events.Key) or not event.is_forwarded or not app.screen_stack:
        return False
    top = app.screen_stack[-1]
    return isinstance(top, Dialog) and event.time < top.opened_after


def held_for_a_dialog(app: App[Any], event: events.Event) -> bool:
    """True if `event`, a key not yet dispatched, was typed ahead of the dialog on top of
    `app`'s screens and taken by it: held for its field, or set aside by a question that
    only a key typed after it answers (an app's `on_event` asks before it dispatches a
    key)."""
    if not isinstance(event, events.Key) or not app.screen_stack:
        return False
    top = app.screen_stack[-1]
    return isinstance(top, Dialog) and top.type_ahead(event)
