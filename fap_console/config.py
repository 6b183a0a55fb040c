"""Console configuration: servo names, permitted angles, failsafe values, rates, port.

A plain frozen dataclass with defaults; `load_config` (TOML) lives here too so a
bad file is reported in one place, naming the file, the line and the key.
"""

from __future__ import annotations

import math
import os
import re
import stat
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from . import display_text
from .errors import FapError
from .protocol import SERVO_COUNT, ServoRange

if TYPE_CHECKING:
    import tomllib


@dataclass(frozen=True)
class ServoConfig:
    """One servo output as the user knows it."""

    name: str
    range: ServoRange = field(default_factory=ServoRange)
    failsafe: int = 128
    """Value sent on arming, on STOP and before the port closes while armed."""


DEFAULT_SERVOS: tuple[ServoConfig, ...] = (
    ServoConfig("rudder"),
    ServoConfig("elevator"),
    ServoConfig("throttle", failsafe=0),
    ServoConfig("aux"),
)


@dataclass(frozen=True)
class ConsoleConfig:
    """Everything the client and the console need to know before they start."""

    servos: tuple[ServoConfig, ...] = DEFAULT_SERVOS
    port: str | None = None
    """Default port (device path or pyserial URL); None = the built-in emulator."""
    baud: int = 9600
    poll_hz: float = 10.0
    """Read-back polling rate (0x06 for servos 1-3 plus 0x04 for servo 4)."""
    window: int = 1
    """Requests in flight at once; 1 = stop-and-wait."""
    max_in_flight_bytes: int = 32
    """Bytes an auto window (sweep's default) may have in flight: half of an ATmega's
    64-byte receive buffer; less for a board with a smaller one."""
    probe_hz: float = 2.0
    """Upper bound on mode probes while armed."""
    deadman: float = 120.0
    """Seconds without a key while armed before the console STOPs (0: off)."""
    boot_wait: float = 3.0
    """Seconds the client waits after opening the port for the board to answer a read
    before its first real command (boards that reset on open); 0: no wait."""
    no_reset: bool = False
    """--no-reset: open with DTR and RTS low, so boards that reset on DTR may not."""

    def __post_init__(self) -> None:
        if len(self.servos) != SERVO_COUNT:
            raise ValueError(f"need {SERVO_COUNT} servos, got {len(self.servos)}")
        # load_config says which line; a config built in code is refused here all the same.
        for number, servo in enumerate(self.servos, start=1):
            why = display_text.problem(servo.name)
            if why is not None:
                raise ValueError(f"servo {number}'s name {servo.name!r} {why}")
        if self.port is not None and display_text.problem(self.port):
            raise ValueError(f"port {self.port!r} {display_text.problem(self.port)}")
        if self.baud < 0:
            raise ValueError(f"baud must be >= 0, got {self.baud}")
        if self.window < 1:
            raise ValueError(f"window must be >= 1, got {self.window}")
        if not MIN_IN_FLIGHT_BYTES <= self.max_in_flight_bytes <= MAX_IN_FLIGHT_BYTES:
            raise ValueError(
                f"max_in_flight_bytes must be {MIN_IN_FLIGHT_BYTES}-{MAX_IN_FLIGHT_BYTES}, "
                f"got {self.max_in_flight_bytes}"
            )
        if not math.isfinite(self.deadman) or not 0 <= self.deadman <= MAX_DEADMAN:
            raise ValueError(f"deadman must be 0-{MAX_DEADMAN:g} s, got {self.deadman}")
        if not math.isfinite(self.boot_wait) or not 0 <= self.boot_wait <= MAX_BOOT_WAIT:
            raise ValueError(f"boot_wait must be 0-{MAX_BOOT_WAIT:g} s, got {self.boot_wait}")

    @property
    def failsafe(self) -> tuple[int, ...]:
        return tuple(s.failsafe for s in self.servos)


# --- loading a TOML file ----------------------------------------------------------
#
# Schema (docs/example-config.toml):
#   port = "/dev/ttyUSB0"   baud = 9600   poll_hz = 10.0   window = 1   probe_hz = 2.0
#   deadman = 120   boot_wait = 3.0   max_in_flight_bytes = 32
#   [servo.1] name = "rudder"  low = 20.0  high = 80.0  failsafe = 128      (servos 1-4)
#   (low is the angle at value 0, high at 255: low = 80, high = 20 is a reversed servo)
# Every key is optional; what a file leaves out keeps its default.


class ConfigError(FapError):
    """A config file that cannot be used; the message names the file, the line and the key."""

    def __init__(self, path: str, problem: str, *, key: str | None = None, line: int | None = None):
        self.path = path
        self.key = key
        self.line = line
        self.problem = problem
        # Both reach the terminal: a file name or a quoted TOML key may hold an escape.
        where = display_text.escape(path)
        if line is not None:
            where += f", line {line}"
        if key:
            where += f", key {display_text.escape(key)}"
        super().__init__(f"bad config {where}: {problem}")


_TOP_KEYS = {
    "port",
    "baud",
    "poll_hz",
    "window",
    "max_in_flight_bytes",
    "probe_hz",
    "deadman",
    "boot_wait",
    "servo",
}
_SERVO_KEYS = {"name", "low", "high", "failsafe"}
MAX_WINDOW = 10
"""The most frames a fixed window keeps in flight: as many 3-byte frames as the auto
window's default cap allows (32 bytes, `max_in_flight_bytes`), so `window auto (1-10)` and
`--window 10` say one thing; more buys nothing at 9600 baud and hides a silent board."""
MIN_IN_FLIGHT_BYTES = 3
"""One 3-byte frame: the least an auto window can send."""
MAX_IN_FLIGHT_BYTES = 1024
MAX_POLL_HZ = 50.0
MAX_PROBE_HZ = 2.0
MAX_NAME = 16
MAX_DEADMAN = 86_400.0
"""A day: longer is no operator-presence check at all (0 says that honestly)."""
MAX_BOOT_WAIT = 60.0
"""Seconds: a board that has not answered a minute after the port opened is not booting."""
MAX_CONFIG_BYTES = 1_000_000
"""The example config is 2 kB; a file over a megabyte is not a console config (and a
device such as /dev/zero, never a file, would be read for ever)."""


def load_config(path: str | os.PathLike[str], base: ConsoleConfig | None = None) -> ConsoleConfig:
    """Read a TOML config file over `base` (defaults) and return a new ConsoleConfig.

    Raises ConfigError for a missing or unreadable file, bad TOML, an unknown key,
    a wrong type or a value out of range. Nothing is half-applied: either every
    key in the file is valid and a new config comes back, or nothing does.
    """
    import tomllib  # only with a file to read: a start without one never waits for it

    base = base if base is not None else ConsoleConfig()
    name = os.fspath(path)
    raw = _read_config(name)
    try:
        # utf-8-sig: a BOM (Windows editors write one) is not TOML, so it is dropped.
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = raw[: e.start].count(b"\n") + 1
        raise ConfigError(name, "not UTF-8 text (is it a TOML file?)", line=line) from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise _syntax_error(name, text, e) from None
    return _Checker(name, text).build(doc, base)


_KINDS = (
    (stat.S_ISDIR, "is a directory, not a file"),
    (stat.S_ISFIFO, "is a pipe (FIFO), not a file"),
    (stat.S_ISCHR, "is a character device, not a file"),
    (stat.S_ISBLK, "is a block device, not a file"),
    (stat.S_ISSOCK, "is a socket, not a file"),
)


def _not_a_file(mode: int) -> str | None:
    if stat.S_ISREG(mode):
        return None
    return next((why for test, why in _KINDS if test(mode)), "is not a regular file")


def _read_config(name: str) -> bytes:
    """The file's bytes, refusing at once what is not a regular file of at most 1 MB.

    Opened non-blocking, so a FIFO with no writer is refused rather than waited on,
    and checked again on the open file (it may have been swapped since the stat).
    """
    try:
        fd = os.open(name, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        raise ConfigError(name, "no such file") from None
    except IsADirectoryError:  # Windows: a directory cannot be opened at all
        raise ConfigError(name, "is a directory, not a file") from None
    except OSError as e:
        raise ConfigError(name, f"cannot read it: {e.strerror or e}") from None
    try:
        info = os.fstat(fd)
        kind = _not_a_file(info.st_mode)
        if kind is not None:
            raise ConfigError(name, kind)
        if info.st_size > MAX_CONFIG_BYTES:
            raise ConfigError(name, _too_big(info.st_size))
        # One byte over the limit: a file that grew after the stat is still caught.
        with os.fdopen(fd, "rb", closefd=False) as f:
            raw = f.read(MAX_CONFIG_BYTES + 1)
    except OSError as e:
        raise ConfigError(name, f"cannot read it: {e.strerror or e}") from None
    finally:
        os.close(fd)
    if len(raw) > MAX_CONFIG_BYTES:
        raise ConfigError(name, _too_big(len(raw)))
    return raw


def _too_big(size: int) -> str:
    return (
        f"is {size:,} bytes, over the {MAX_CONFIG_BYTES:,}-byte limit for a config "
        "(is it a TOML config file?)"
    )


def _syntax_error(name: str, text: str, e: tomllib.TOMLDecodeError) -> ConfigError:
    msg = str(e)
    m = re.search(r"\s*\(at line (\d+), column \d+\)$", msg)
    if m is None:
        m = re.search(r"\s*\(at end of document\)$", msg)
        line = text.count("\n") + 1 if m else None
    else:
        line = int(m.group(1))
    problem = msg[: m.start()] if m else msg
    key = None
    if line is not None:
        lines = text.splitlines()
        if 0 < line <= len(lines):
            km = _KEY_LINE.match(lines[line - 1])
            key = _dotted(km.group(1)) if km else None
    return ConfigError(
        name, f"not valid TOML: {problem[:1].lower()}{problem[1:]}", key=key, line=line
    )


_HEADER = re.compile(r"^\s*\[\[?\s*([^\]]+?)\s*\]\]?\s*(#.*)?$")
_KEY_LINE = re.compile(
    r"""^\s*((?:[A-Za-z0-9_\-]+|"[^"]*"|'[^']*')(?:\s*\.\s*(?:[A-Za-z0-9_\-]+|"[^"]*"|'[^']*'))*)\s*="""
)


def _split_key(key: str) -> tuple[str, ...]:
    parts = re.findall(r"""[A-Za-z0-9_\-]+|"[^"]*"|'[^']*'""", key)
    return tuple(p[1:-1] if p[:1] in "\"'" else p for p in parts)


def _dotted(key: str) -> str:
    return ".".join(_split_key(key))


def _locate(text: str, path: tuple[str, ...]) -> int | None:
    """The line where the key (or table) at `path` is written, found in the text.

    tomllib gives no positions for values, so the loader finds them itself: table
    headers set the current table, `a.b = ...` lines add to it. Inline tables are
    not looked into (the line of their outer key is returned instead).
    """
    table: tuple[str, ...] = ()
    best: int | None = None
    for number, line in enumerate(text.splitlines(), start=1):
        header = _HEADER.match(line)
        if header and not _KEY_LINE.match(line):
            table = _split_key(header.group(1))
            if table == path:
                return number
            if best is None and table[: len(path)] == path:
                best = number  # [servos.3] for the unknown key "servos"
            continue
        km = _KEY_LINE.match(line)
        if km is None:
            continue
        full = table + _split_key(km.group(1))
        if full == path:
            return number
        if best is None and (path[: len(full)] == full or full[: len(path)] == path):
            # The key lives inside an inline table on this line, or this line is
            # inside the key (servos.3.name = ... for the unknown key "servos").
            best = number
    return best


class _Checker:
    """Validates a parsed document key by key, with positions for every complaint."""

    def __init__(self, name: str, text: str) -> None:
        self.name = name
        self.text = text

    def fail(self, path: tuple[str, ...], problem: str) -> ConfigError:
        return ConfigError(
            self.name, problem, key=".".join(path) or None, line=_locate(self.text, path)
        )

    def unknown(self, path: tuple[str, ...], known: set[str]) -> ConfigError:
        choices = ", ".join(sorted(known))
        return self.fail(path, f"unknown key (known keys: {choices})")

    def shown(self, path: tuple[str, ...], value: str) -> str:
        """`value` if every character of it shows on a terminal as itself (it is displayed)."""
        why = display_text.problem(value)
        if why is not None:
            # repr escapes every character display_text calls unsafe.
            raise self.fail(path, f"must be plain text, no control characters: {value!r} {why}")
        return value

    def integer(self, path: tuple[str, ...], value: object, low: int, high: int | None) -> int:
        if not isinstance(value, int) or isinstance(value, bool):
            raise self.fail(path, f"must be an integer, got {_show(value)}")
        if value < low or (high is not None and value > high):
            span = f"{low}-{high}" if high is not None else f">= {low}"
            raise self.fail(path, f"must be {span}, got {value}")
        return value

    def number(self, path: tuple[str, ...], value: object, low: float, high: float) -> float:
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise self.fail(path, f"must be a number, got {_show(value)}")
        if not math.isfinite(value) or not low <= value <= high:
            raise self.fail(path, f"must be {low:g}-{high:g}, got {value:g}")
        return float(value)

    def positive(self, path: tuple[str, ...], value: object, high: float) -> float:
        if not isinstance(value, int | float) or isinstance(value, bool):
            raise self.fail(path, f"must be a number, got {_show(value)}")
        if not math.isfinite(value) or not 0 < value <= high:
            raise self.fail(path, f"must be above 0 and at most {high:g}, got {value:g}")
        return float(value)

    def build(self, doc: dict[str, object], base: ConsoleConfig) -> ConsoleConfig:
        for key in doc:
            if key not in _TOP_KEYS:
                raise self.unknown((key,), _TOP_KEYS)
        changes: dict[str, Any] = {}
        if "port" in doc:
            port = doc["port"]
            if not isinstance(port, str) or not port.strip():
                raise self.fail(
                    ("port",), f"must be a device path or URL string, got {_show(port)}"
                )
            changes["port"] = self.shown(("port",), port.strip())
        if "baud" in doc:
            changes["baud"] = self.integer(("baud",), doc["baud"], 1, 4_000_000)
        if "poll_hz" in doc:
            # 0 is allowed: polling off until the user turns it on.
            changes["poll_hz"] = self.number(("poll_hz",), doc["poll_hz"], 0.0, MAX_POLL_HZ)
        if "probe_hz" in doc:
            changes["probe_hz"] = self.positive(("probe_hz",), doc["probe_hz"], MAX_PROBE_HZ)
        if "deadman" in doc:
            # 0 is allowed: the check is off.
            changes["deadman"] = self.number(("deadman",), doc["deadman"], 0.0, MAX_DEADMAN)
        if "boot_wait" in doc:
            # 0 is allowed: no wait (a board that never resets on open).
            changes["boot_wait"] = self.number(("boot_wait",), doc["boot_wait"], 0.0, MAX_BOOT_WAIT)
        if "window" in doc:
            changes["window"] = self.integer(("window",), doc["window"], 1, MAX_WINDOW)
        if "max_in_flight_bytes" in doc:
            changes["max_in_flight_bytes"] = self.integer(
                ("max_in_flight_bytes",),
                doc["max_in_flight_bytes"],
                MIN_IN_FLIGHT_BYTES,
                MAX_IN_FLIGHT_BYTES,
            )
        if "servo" in doc:
            changes["servos"] = self.servos(doc["servo"], base.servos)
        return replace(base, **changes)

    def servos(self, table: object, base: tuple[ServoConfig, ...]) -> tuple[ServoConfig, ...]:
        if not isinstance(table, dict):
            raise self.fail(("servo",), "must be tables [servo.1] ... [servo.4]")
        servos = list(base)
        for key, entry in table.items():
            path: tuple[str, ...] = ("servo", key)
            if key not in {str(n) for n in range(1, SERVO_COUNT + 1)}:
                raise self.fail(
                    path,
                    f"servos are numbered 1-{SERVO_COUNT}: use [servo.1] ... [servo.{SERVO_COUNT}]",
                )
            if not isinstance(entry, dict):
                raise self.fail(path, f"must be a table [servo.{key}], got {_show(entry)}")
            index = int(key) - 1
            servos[index] = self.servo(path, entry, servos[index])
        named = {int(k) - 1 for k, v in table.items() if isinstance(v, dict) and "name" in v}
        for index, servo in enumerate(servos):
            for other in range(index + 1, len(servos)):
                if servos[other].name == servo.name:
                    # Blame the servo whose name the file set (the later one if both).
                    culprit, first = (
                        (index, other) if index in named and other not in named else (other, index)
                    )
                    path = ("servo", str(culprit + 1), "name")
                    raise self.fail(path, f"name {servo.name!r} is already servo {first + 1}'s")
        return tuple(servos)

    def servo(
        self, path: tuple[str, ...], entry: dict[str, object], old: ServoConfig
    ) -> ServoConfig:
        for key in entry:
            if key not in _SERVO_KEYS:
                raise self.unknown((*path, key), _SERVO_KEYS)
        name = old.name
        if "name" in entry:
            value = entry["name"]
            if not isinstance(value, str) or not value.strip() or len(value.strip()) > MAX_NAME:
                raise self.fail(
                    (*path, "name"),
                    f"must be a name of 1-{MAX_NAME} characters, got {_show(value)}",
                )
            name = self.shown((*path, "name"), value.strip())
        low = (
            self.number((*path, "low"), entry["low"], -360, 360)
            if "low" in entry
            else old.range.low
        )
        high = (
            self.number((*path, "high"), entry["high"], -360, 360)
            if "high" in entry
            else old.range.high
        )
        if low == high:  # low > high is a reversed servo: value 0 at `low`
            where = (*path, "high") if "high" in entry else (*path, "low")
            raise self.fail(
                where, f"permitted angle needs two different ends, got low = high = {low:g}"
            )
        failsafe = old.failsafe
        if "failsafe" in entry:
            failsafe = self.integer((*path, "failsafe"), entry["failsafe"], 0, 255)
        return ServoConfig(name, ServoRange(low, high), failsafe)


def _show(value: object) -> str:
    """A value as the user wrote it, with its TOML type, for error messages."""
    kinds = {
        bool: "boolean",
        int: "integer",
        float: "number",
        str: "string",
        list: "array",
        dict: "table",
    }
    kind = kinds.get(type(value), type(value).__name__)
    if isinstance(value, dict | list):
        return f"a {kind}"
    text = (
        repr(value)
        if isinstance(value, str)
        else str(value).lower()
        if isinstance(value, bool)
        else str(value)
    )
    return f"{kind} {text}"
