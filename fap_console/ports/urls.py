"""Port URLs: which scheme, whether pyserial can open it, what ser2net's RFC 2217 needs."""

from __future__ import annotations

import importlib

EMULATOR_URL = "fapemu://"
SCHEMES_HELP = "use a device path, fapemu://, socket://HOST:PORT, rfc2217://HOST:PORT or loop://"


def is_url(port: str) -> bool:
    return "://" in port


def scheme(url: str) -> str:
    """The URL's scheme in lower case, "" for a device path."""
    return url.split("://", 1)[0].lower() if is_url(url) else ""


def unknown_scheme(url: str) -> str | None:
    """The scheme of `url` if pyserial has no handler for it (it can never open), else None.

    The same lookup `serial.serial_for_url` makes, without building a port.
    """
    import serial

    if not is_url(url):
        return None
    name = scheme(url)
    for package in serial.protocol_handler_packages:
        try:
            importlib.import_module(package)
            importlib.import_module(f".protocol_{name}", package)
        except ImportError:
            continue
        return None
    return name


IGNORE_SET_CONTROL = "ign_set_control"


def rfc2217_url(url: str) -> str:
    """`url` as pyserial must be given it for ser2net: with `ign_set_control` unless it has it.

    pyserial waits up to 3 s for the server to confirm every SET_CONTROL (DTR,
    RTS, flow control) and fails the open without it; ser2net confirms none it
    cannot apply (a device without modem lines: a pty, many adapters), so the
    plain URL never opens. The board protocol uses no control lines, so not
    waiting for those answers loses nothing.
    """
    if scheme(url) != "rfc2217":
        return url
    query = url.partition("?")[2]
    if IGNORE_SET_CONTROL in (part.split("=", 1)[0] for part in query.split("&")):
        return url
    return url + ("&" if query else "" if url.endswith("?") else "?") + IGNORE_SET_CONTROL


def register_emulator() -> bool:
    """Let pyserial open `fapemu://` (the emulator's handler package); False if not installed.

    Called by the entry points (the CLI, `create_app`), never by the link: a URL
    scheme registration through `serial.protocol_handler_packages`, after which the
    emulator opens exactly like any other pyserial URL. A script of its own that
    opens `fapemu://` calls it (or `emulator.register()`) first.
    """
    try:
        import emulator
    except ImportError:  # pragma: no cover - the emulator is optional
        return False
    emulator.register()
    return True
