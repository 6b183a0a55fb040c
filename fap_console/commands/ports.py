"""`fap-console ports`: the serial ports this machine has, and the built-in emulator."""

from __future__ import annotations

import argparse

from ..config import ConsoleConfig
from .common import Output

EMULATOR = ("fapemu://", "built-in board emulator (no hardware needed)", "")


def list_ports() -> list[tuple[str, str, str]]:
    """(device, description, hardware id) for every serial port pyserial finds, sorted."""
    from serial.tools import list_ports as lp

    found = [(p.device, p.description, p.hwid) for p in lp.comports()]
    return sorted(found)


def run(args: argparse.Namespace, config: ConsoleConfig, out: Output) -> int:
    ports = list_ports()
    if out.json:
        for device, description, hwid in [*ports, EMULATOR]:
            out.emit(
                {
                    "device": device,
                    "description": description,
                    "hwid": hwid,
                    "emulator": device == EMULATOR[0],
                }
            )
        return 0
    from rich.table import Table

    table = Table("device", "description", "hardware id", box=None, pad_edge=False)
    for device, description, hwid in ports:
        table.add_row(device, description, hwid)
    table.add_row(*EMULATOR)
    out.console.print(table)
    if not ports:
        out.note("no serial ports found (is the board plugged in?); fapemu:// needs none")
    return 0
