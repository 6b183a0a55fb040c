"""Port URLs: which scheme, whether pyserial can open it, what ser2net's RFC 2217 needs."""

from __future__ import annotations

import importlib
from types import ModuleType
from urllib.parse import urlsplit

from ...errors import PortError

EMULATOR_URL = "fapemu://"
SCHEMES_HELP = "use a device path, fapemu://, socket://HOST:PORT, rfc2217://HOST:PORT or loop://"


def is_url(port: str) -> bool:
    return "://" in port


def scheme(url: str) -> str:
    """The URL's scheme in lower case, "" for a device path."""
    return url.split("://", 1)[0].lower() if is_url(url) else ""


def _handler(url: str) -> ModuleType | None:
    """pyserial's handler module for the URL's scheme, found as `serial.serial_for_url`
    finds it (`protocol_<scheme>` in each handler package), or None if there is none."""
    import serial

    name = scheme(url)
    for package in serial.protocol_handler_packages:
        try:
            importlib.import_module(package)
            return importlib.import_module(f".protocol_{name}", package)
        except ImportError:
            continue
    return None


def unknown_scheme(url: str) -> str | None:
    """The scheme of `url` if pyserial has no handler for it (it can never open), else None.

    The same lookup `serial.serial_for_url` makes, without building a port.
    """
    if not is_url(url) or _handler(url) is not None:
        return None
    return scheme(url)


class BadPortURL(PortError):
    """A URL no port can be opened with: an unknown scheme, a bad option, no HOST:PORT.
    A usage error to the command line (exit 2), like any other bad argument."""

    def __init__(self, url: str, problem: str, where: str = "") -> None:
        said = f" ({where})" if where else ""
        super().__init__(f"bad port URL {url}{said}: {problem}")
        self.url = url
        self.problem = problem


_NEEDS_HOST_PORT = ("socket", "rfc2217")
_FINDS_A_DEVICE = ("hwgrep",)
"""Schemes whose `from_url` looks a device up instead of parsing an address: whether
one matches is the open's to say (exit 1, no such port), not a fault of the URL."""


def url_problem(url: str) -> str | None:
    """Why `url` can never be opened, in a few words; None for a device path or a URL its
    handler accepts (the port may still fail to open: nothing is opened here).

    The handler judges its own URL through `from_url`, the parser pyserial's handler
    classes have and call from `open()` (fapemu:// too). socket:// and rfc2217:// are
    checked for HOST:PORT first: pyserial 3.5's parsers raise TypeError without a port.
    """
    from serial import SerialException

    if not is_url(url):
        return None
    module = _handler(url)
    name = scheme(url)
    if module is None:
        return f"unknown scheme {name!r} ({SCHEMES_HELP})"
    if name in _NEEDS_HOST_PORT:
        try:
            parts = urlsplit(url)
            port = parts.port
        except ValueError:
            parts, port = None, None
        if parts is None or not parts.hostname or port is None:
            return f"expected {name}://HOST:PORT"
    handler = getattr(module, "Serial", None)
    parse = getattr(handler, "from_url", None)
    if handler is None or parse is None or name in _FINDS_A_DEVICE:
        return None  # hwgrep://, alt://: they name another port, judged when it opens
    try:
        parse(handler(), url)
    except (SerialException, ValueError) as e:
        text = str(e).strip()
        return text.splitlines()[0] if text else f"its {name}:// handler refuses it"
    except Exception as e:  # noqa: BLE001 - a handler's parser tripping over its own message
        # (pyserial 3.5's socket:// on an unknown option raises KeyError formatting it).
        return f"its {name}:// handler refuses it ({type(e).__name__})"
    return None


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
