"""PortPicker: choose the serial ports pyserial lists, the built-in emulator, or type a URL."""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import ClassVar

from textual.app import ComposeResult
from textual.binding import Binding, BindingType
from textual.containers import Vertical
from textual.widgets import Input, OptionList, Static
from textual.widgets.option_list import Option

from .dialog import Dialog, DialogInput

BUILTIN = ""
"""The choice that means "the built-in emulator" (create_app's port=None)."""


@dataclass(frozen=True)
class PortChoice:
    port: str
    """Device path or pyserial URL; BUILTIN for the built-in emulator."""
    label: str


def unknown_scheme(url: str) -> str | None:
    """The scheme of `url` if pyserial has no handler for it (it can never open), else None.

    The same lookup `serial.serial_for_url` makes, without building a port.
    """
    import serial

    if "://" not in url:
        return None
    scheme = url.split("://", 1)[0].lower()
    for package in serial.protocol_handler_packages:
        try:
            importlib.import_module(package)
            importlib.import_module(f".protocol_{scheme}", package)
        except ImportError:
            continue
        return None
    return scheme


def list_choices() -> list[PortChoice]:
    """The built-in emulator first, then what `serial.tools.list_ports.comports()` finds."""
    from serial.tools import list_ports

    choices = [PortChoice(BUILTIN, "built-in emulator (fapemu://)")]
    for info in sorted(list_ports.comports(), key=lambda p: p.device):
        description = info.description if info.description not in ("", "n/a") else ""
        choices.append(PortChoice(info.device, f"{info.device}  {description}".rstrip()))
    return choices


class PortPicker(Dialog[str | None]):
    """Dismisses with the chosen port (BUILTIN for the emulator) or None (escape)."""

    BINDINGS: ClassVar[list[BindingType]] = [Binding("escape", "cancel", "Cancel")]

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
        if scheme is not None:
            # It would never open: say so here rather than "retrying" for ever.
            self.query_one("#ports-error", Static).update(
                f"unknown scheme {scheme!r}: use a device path, fapemu://, "
                "socket://HOST:PORT, rfc2217://HOST:PORT or loop://"
            )
            return
        self.dismiss(url)

    def on_mount(self) -> None:
        if getattr(self.app, "steady", False):
            for field in self.query(Input):
                field.cursor_blink = False

    def action_cancel(self) -> None:
        self.dismiss(None)
