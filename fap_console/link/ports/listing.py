"""The serial ports this machine lists: USB ids, serial numbers, by-id names, latency timers."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

BY_ID_DIR = "/dev/serial/by-id"
USB_SERIAL_SYSFS = "/sys/bus/usb-serial/devices"


@dataclass(frozen=True)
class PortInfo:
    """One serial port the OS lists."""

    device: str
    description: str = ""
    vid_pid: str = ""
    """USB vendor:product id in hex ("0403:6001"), "" for other ports."""
    serial_number: str = ""
    by_id: tuple[str, ...] = ()
    """Linux's stable names for it (/dev/serial/by-id/...), which survive replugging."""
    latency_ms: int | None = None
    """The USB adapter's latency timer (Linux usb-serial), None where not exposed."""
    hwid: str = ""
    """pyserial's hardware id text ("USB VID:PID=0403:6001 SER=A9XYZ LOCATION=1-1")."""


def by_id_names(directory: str = BY_ID_DIR) -> dict[str, list[str]]:
    """Real device path -> its /dev/serial/by-id names (empty where there are none)."""
    names: dict[str, list[str]] = {}
    try:
        entries = sorted(os.listdir(directory))
    except OSError:
        return names
    for entry in entries:
        link = os.path.join(directory, entry)
        names.setdefault(os.path.realpath(link), []).append(link)
    return names


def usb_serial_name(port: str) -> str | None:
    """`ttyUSB0` for a port that is (or links to) a Linux usb-serial device, else None.

    Those devices (FTDI, CP210x, CH340...) are all named ttyUSBn and each has a
    latency timer; a pty, a URL or a CDC-ACM ttyACMn has none.
    """
    if "://" in port:
        return None
    name = os.path.basename(os.path.realpath(port))
    return name if re.fullmatch(r"ttyUSB\d+", name) else None


def latency_timer_path(name: str, sysfs: str = USB_SERIAL_SYSFS) -> str:
    """The latency timer file of usb-serial device `name` (`usb_serial_name`)."""
    return f"{sysfs}/{name}/latency_timer"


def latency_timer(device: str, sysfs: str = USB_SERIAL_SYSFS) -> int | None:
    """The latency timer in ms of a Linux usb-serial device (ttyUSBn), else None."""
    path = os.path.join(sysfs, os.path.basename(os.path.realpath(device)), "latency_timer")
    try:
        with open(path, encoding="ascii") as f:
            return int(f.read().strip())
    except (OSError, ValueError):
        return None


def list_ports(by_id_dir: str = BY_ID_DIR, sysfs: str = USB_SERIAL_SYSFS) -> list[PortInfo]:
    """Every serial port pyserial lists (COM ports, /dev/cu.*, /dev/tty*), sorted by device."""
    try:
        from serial.tools import list_ports as lp

        found = lp.comports()
    except Exception:  # listing is advisory; never let it hide the real error
        return []
    aliases = by_id_names(by_id_dir)
    ports = []
    for p in found:
        vid_pid = f"{p.vid:04x}:{p.pid:04x}" if p.vid is not None and p.pid is not None else ""
        description = p.description if p.description not in (None, "n/a") else ""
        ports.append(
            PortInfo(
                device=p.device,
                description=description,
                vid_pid=vid_pid,
                serial_number=p.serial_number or "",
                by_id=tuple(aliases.get(os.path.realpath(p.device), ())),
                latency_ms=latency_timer(p.device, sysfs),
                hwid=p.hwid if p.hwid not in (None, "n/a") else "",
            )
        )
    return sorted(ports, key=lambda p: p.device)


def ports_hint() -> str:
    """The ports that exist, for a "no such port" line."""
    ports = list_ports()
    if not ports:
        return "no serial ports found (is the board plugged in?)"
    listed = ", ".join(
        f"{p.device} ({p.description})" if p.description else p.device for p in ports
    )
    return f"ports that exist: {listed}"


def vid_pid_of(device: str) -> str:
    """The USB vendor:product id of `device` if pyserial lists it, else ""."""
    real = os.path.realpath(device)
    for p in list_ports():
        if os.path.realpath(p.device) == real:
            return p.vid_pid
    return ""
