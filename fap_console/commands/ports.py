"""`fap-console ports`: the serial ports this machine has, and the built-in emulator."""

from __future__ import annotations

import argparse

from ..config import ConsoleConfig
from ..link.ports import EMULATOR_URL, USB_SERIAL_SYSFS, PortInfo, list_ports
from .common import Output

EMULATOR = PortInfo(EMULATOR_URL, "built-in board emulator (no hardware needed)")

SLOW_LATENCY_MS = 1
"""A latency timer above this delays every reply (FTDI adapters default to 16 ms)."""


COLUMNS = ("device", "description", "usb id", "serial", "latency")


def table_rows(ports: list[PortInfo]) -> tuple[tuple[str, ...], list[tuple[str, ...]]]:
    """The header and rows of the table: columns no port fills are left out."""
    full = [
        (
            p.device,
            p.description,
            p.vid_pid,
            p.serial_number,
            "" if p.latency_ms is None else f"{p.latency_ms} ms",
        )
        for p in ports
    ]
    keep = [i for i in range(len(COLUMNS)) if i < 2 or any(row[i] for row in full)]
    return tuple(COLUMNS[i] for i in keep), [tuple(row[i] for i in keep) for row in full]


def by_id_lines(ports: list[PortInfo]) -> list[str]:
    """ "DEVICE is also NAME" for each /dev/serial/by-id name (the one to put in a config:
    it names the adapter, not the order it was plugged in)."""
    return [f"{p.device} is also {name}" for p in ports for name in p.by_id]


def latency_note(ports: list[PortInfo]) -> str | None:
    """One line for adapters whose latency timer slows every round trip, else None."""
    slow = [p for p in ports if p.latency_ms is not None and p.latency_ms > SLOW_LATENCY_MS]
    if not slow:
        return None
    p = slow[0]
    name = p.device.rsplit("/", 1)[-1]
    return (
        f"latency: {p.device} holds replies up to {p.latency_ms} ms (its USB adapter's latency "
        f"timer); for round trips near the wire's 6 ms: "
        f"echo 1 | sudo tee {USB_SERIAL_SYSFS}/{name}/latency_timer"
    )


def run(args: argparse.Namespace, config: ConsoleConfig, out: Output) -> int:
    ports = list_ports()
    if out.json:
        for p in [*ports, EMULATOR]:
            out.emit(
                {
                    "device": p.device,
                    "description": p.description,
                    "vid_pid": p.vid_pid,
                    "serial_number": p.serial_number,
                    "by_id": list(p.by_id),
                    "latency_ms": p.latency_ms,
                    "hwid": p.hwid,
                    "emulator": p is EMULATOR,
                }
            )
        # Every --json command ends with its "ok" object (README): a script reads to it.
        out.result({"command": "ports", "ports": len(ports) + 1, "ok": True})
        return 0
    from rich.table import Table

    header, body = table_rows([*ports, EMULATOR])
    table = Table(*header, box=None, pad_edge=False)
    for row in body:
        table.add_row(*row)
    out.console.print(table)
    for line in by_id_lines(ports):
        out.line(line)
    if not ports:
        out.note("no serial ports found (is the board plugged in?); fapemu:// needs none")
    note = latency_note(ports)
    if note:
        out.note(note)
    return 0
