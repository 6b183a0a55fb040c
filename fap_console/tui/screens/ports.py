"""PortPicker: choose the serial ports pyserial lists, the built-in emulator, or type a URL."""

from __future__ import annotations

from dataclasses import dataclass

from textual.app import ComposeResult
from textual.containers import Vertical
from textual.widgets import Input, OptionList, Static
from textual.widgets.option_list import Option

from ... import display_text
from ...link.ports import SCHEMES_HELP, list_ports, unknown_scheme, url_problem
from .dialog import DialogInput, InputDialog

BUILTIN = ""
"""The choice that means "the built-in emulator" (create_app's port=None)."""


@dataclass(frozen=True)
class PortChoice:
    port: str
    """Device path or pyserial URL; BUILTIN for the built-in emulator."""
    label: str


def list_choices() -> list[PortChoice]:
    """The built-in emulator first, then every serial port the OS lists (`ports.list_ports`)."""
    choices = [PortChoice(BUILTIN, "built-in emulator (fapemu://)")]
    for info in list_ports():
        choices.append(PortChoice(info.device, f"{info.device}  {info.description}".rstrip()))
    return choices


class PortPicker(InputDialog[str | None]):
    """Dismisses with the chosen port (BUILTIN for the emulator) or None (escape)."""

    def __init__(self, choices: list[PortChoice] | None = None) -> None:
        super().__init__()
        self._choices = list_choices() if choices is None else choices

    def compose_dialog(self) -> ComposeResult:
        with Vertical(id="ports-box") as box:
            box.border_title = "Pick a port (enter connects, escape cancels)"
            yield OptionList(
                *(Option(c.label, id=str(i)) for i, c in enumerate(self._choices)),
                id="ports-list",
            )
            yield Static("or type a device path or pyserial URL:", markup=False)
            yield DialogInput(placeholder="/dev/ttyUSB0, socket://host:port, ...", id="ports-url")
            yield Static("", id="ports-error", markup=False)

    def on_option_list_option_selected(self, event: OptionList.OptionSelected) -> None:
        event.stop()
        self.dismiss(self._choices[event.option_index].port)

    def on_input_submitted(self, event: Input.Submitted) -> None:
        event.stop()
        url = event.value.strip()
        if not url:
            return
        scheme = unknown_scheme(url)
        # It would never open: say so here rather than "retrying" for ever (the CLI's
        # checks: url_problem, and text the mode bar can show).
        unshown = display_text.problem(url)
        problem = (
            f"unknown scheme {scheme!r}: {SCHEMES_HELP}"
            if scheme is not None
            else f"the URL {unshown}: type plain text"
            if unshown is not None
            else url_problem(url)
        )
        if problem is not None:
            self.query_one("#ports-error", Static).update(display_text.escape(problem))
            return
        self.dismiss(url)
