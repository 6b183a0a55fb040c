"""Offline emulator of the interface board: firmware model, wire model, ways to serve it.

`register()` makes `serial.serial_for_url("fapemu://...")` work; `get_board(name)`
returns the live board behind `fapemu://NAME` for UIs and tests.
"""

from __future__ import annotations

from .board import Board, Disconnected, forget_board, get_board
from .firmware import Firmware, Mode
from .model import BoardModel
from .options import BoardConfig, OptionError

HANDLER_PACKAGE = "emulator.urlhandler"

__all__ = [
    "Board",
    "BoardConfig",
    "BoardModel",
    "Disconnected",
    "Firmware",
    "Mode",
    "OptionError",
    "forget_board",
    "get_board",
    "register",
]


def register() -> None:
    """Let pyserial open `fapemu://` URLs (idempotent)."""
    import serial

    if HANDLER_PACKAGE not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(HANDLER_PACKAGE)
