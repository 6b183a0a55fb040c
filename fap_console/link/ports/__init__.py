"""Serial ports and port URLs: listing, scheme checks, who else holds a device, open messages.

The link (`link.open_port`) opens ports; this package answers the questions
around it that need the operating system: which ports exist (`listing`: USB
ids, /dev/serial/by-id names, the Linux latency timer), what a URL needs
(`urls`: ser2net's RFC 2217), and who may open a device (`access`: other
programs that hold it, its group when permission is denied, TIOCEXCL).
Everything POSIX-only is guarded, so it imports and answers (with less) on
Windows.
"""

from __future__ import annotations

from .access import (
    LINK_SETTLES_S,
    MODEMMANAGER,
    PROC,
    Holder,
    busy_message,
    hold_exclusively,
    holders,
    permission_message,
    stale_link,
)
from .listing import (
    BY_ID_DIR,
    USB_SERIAL_SYSFS,
    PortInfo,
    by_id_names,
    latency_timer,
    list_ports,
    ports_hint,
    vid_pid_of,
)
from .urls import (
    EMULATOR_URL,
    IGNORE_SET_CONTROL,
    SCHEMES_HELP,
    BadPortURL,
    is_url,
    register_emulator,
    rfc2217_url,
    scheme,
    unknown_scheme,
    url_problem,
)

__all__ = [
    "BY_ID_DIR",
    "EMULATOR_URL",
    "IGNORE_SET_CONTROL",
    "LINK_SETTLES_S",
    "MODEMMANAGER",
    "PROC",
    "SCHEMES_HELP",
    "USB_SERIAL_SYSFS",
    "BadPortURL",
    "Holder",
    "PortInfo",
    "busy_message",
    "by_id_names",
    "hold_exclusively",
    "holders",
    "is_url",
    "register_emulator",
    "latency_timer",
    "list_ports",
    "permission_message",
    "ports_hint",
    "rfc2217_url",
    "scheme",
    "stale_link",
    "unknown_scheme",
    "url_problem",
    "vid_pid_of",
]
