"""Line-based control of a running board (stdin of `fap-emulator`): parse a line, apply it.

    mode manual | mode auto          rc 10,20,30,40 | rc drift
    stick 2 200 | stick 2 sweep      (the person's hand on one stick; the others rest)
    stick 3 sweep 0                  (... and let go of it there: a throttle left closed)
    defect swap 1:2 | defect NAME off (a faulty board: see defects.py)
    fault drop 3 | fault drop all    fault corrupt 5 | fault garbage 2
    fault split 2ms                  fault latency 16ms | fault latency 0.05s | fault NAME off
    fault clear                      fault noise 3 (the next 3 servo commands damaged)
    unplug 3s (pull the cable for 3 s; the board keeps its state) | replug
    status | requests | help | quit

Times carry their unit (16ms, 0.05s; a bare number other than 0 is refused).
Each accepted line returns one short confirmation; a bad line raises
`ControlError` with a one-line message and changes nothing.
"""

from __future__ import annotations

from collections.abc import Callable

from .board import Board, describe
from .defects import DEFECT_NAMES
from .faults import FAULT_NAMES, format_fault
from .options import OptionError, parse_fault, parse_mode, parse_rc, parse_seconds

HELP = (
    "commands: mode auto|manual; rc V1,V2,V3,V4|drift; stick N VALUE|sweep [END]; "
    f"defect {'|'.join(DEFECT_NAMES)} VALUE|off; "
    f"fault {'|'.join(FAULT_NAMES)} VALUE|off; fault clear; unplug TIME; replug; "
    "status; requests; help; quit"
)


class ControlError(ValueError):
    """A control line that cannot be applied; the message says why, in one line."""


class Quit(Exception):
    """The `quit` line: the server should stop."""


MAX_UNPLUG = 600.0
"""Seconds an `unplug` may last at most (longer is surely a typo)."""


def handle(
    board: Board,
    line: str,
    *,
    client_present: Callable[[], bool | None] | None = None,
    unplug: Callable[[float | None], str] | None = None,
) -> str | None:
    """Apply one control line to `board`; the confirmation, or None for a blank line.

    `client_present` tells `status` whether a console is on the other end, when
    the board's own port session cannot (a pty's session lasts as long as the
    server); None from it drops the `client=` field rather than guess. `unplug`
    pulls the server's cable for some seconds (None: plugs it back now).
    """
    words = line.split()
    if not words:
        return None
    cmd, args = words[0].lower(), words[1:]
    line = " ".join(words)
    try:
        if cmd == "quit":
            _nothing_after(cmd, args, line)
            raise Quit
        if cmd == "status":
            _nothing_after(cmd, args, line)
            status = board.status()
            if client_present is not None:
                status["connected"] = client_present()
            return "status " + describe(status)
        if cmd == "requests":
            # What the board received, oldest first: tests check what came first.
            _nothing_after(cmd, args, line)
            return "requests " + ",".join(f.hex() for f in board.requests())
        if cmd == "help":
            return HELP
        if cmd == "mode":
            if len(args) != 1:
                raise ControlError(f"mode: expected 'mode auto' or 'mode manual', got {line!r}")
            mode = parse_mode(args[0])
            board.set_mode(mode)
            return f"mode {mode}"
        if cmd == "rc":
            if not args:
                raise ControlError(f"rc: expected 'rc V1,V2,V3,V4' or 'rc drift', got {line!r}")
            # "rc 1, 2, 3, 4" is one list typed with spaces after the commas.
            rc = parse_rc(" ".join(args))
            board.set_rc(rc)
            return "rc drift" if rc is None else "rc " + ",".join(map(str, rc))
        if cmd == "fault":
            return _fault(board, args, line)
        if cmd in ("unplug", "replug"):
            return _unplug(cmd, args, line, unplug)
        if cmd == "stick":
            return _stick(board, args, line)
        if cmd == "defect":
            if len(args) != 2:
                raise ControlError(f"defect: expected 'defect NAME VALUE|off', got {line!r}")
            board.set_defect(args[0].lower(), args[1])
            return f"defect {args[0].lower()} {args[1].lower()}"
    except OptionError as e:
        raise ControlError(str(e)) from None
    raise ControlError(f"unknown command {words[0]!r} ({HELP})")


def _unplug(
    cmd: str, args: list[str], line: str, unplug: Callable[[float | None], str] | None
) -> str:
    if unplug is None:
        raise ControlError(f"{cmd}: this board has no cable to pull")
    if cmd == "replug":
        _nothing_after(cmd, args, line)
        return unplug(None)
    usage = f"unplug: expected 'unplug TIME' (3s, 500ms; at most {MAX_UNPLUG:g}s), got {line!r}"
    if len(args) != 1:
        raise ControlError(usage)
    try:
        seconds = parse_seconds("unplug", args[0])
    except OptionError as e:
        raise ControlError(str(e)) from None
    if not 0 < seconds <= MAX_UNPLUG:
        raise ControlError(usage)
    return unplug(seconds)


def _nothing_after(cmd: str, args: list[str], line: str) -> None:
    if args:
        raise ControlError(f"{cmd}: takes nothing after it, got {line!r}")


def _fault(board: Board, args: list[str], line: str) -> str:
    if args and args[0].lower() == "clear":
        _nothing_after("fault clear", args[1:], line)
        board.clear_faults()
        return "fault clear"
    if len(args) != 2:
        raise ControlError(
            f"fault: expected 'fault NAME VALUE' or 'fault clear'"
            f" (NAME {'|'.join(FAULT_NAMES)}, VALUE or off), got {line!r}"
        )
    name = args[0].lower()
    value = parse_fault(name, args[1])
    board.set_fault(name, value)
    return f"fault {name} {format_fault(name, value)}"


def _stick(board: Board, args: list[str], line: str) -> str:
    usage = (
        "stick: expected 'stick N VALUE' or 'stick N sweep [END]' (N 1-4, VALUE and END "
        f"0-255), got {line!r}"
    )
    if len(args) not in (2, 3) or not args[0].isdigit() or not 1 <= int(args[0]) <= 4:
        raise ControlError(usage)
    channel, what = int(args[0]), args[1].lower()
    if what == "sweep":
        end = _stick_value(args[2], usage) if len(args) == 3 else None
        board.sweep_stick(channel, end)
        return f"stick {channel} sweep" + ("" if end is None else f" {end}")
    if len(args) != 2:
        raise ControlError(usage)
    board.move_stick(channel, _stick_value(what, usage))
    return f"stick {channel} {int(what)}"


def _stick_value(text: str, usage: str) -> int:
    if not text.isdigit() or not text.isascii() or int(text) > 255:
        raise ControlError(usage)
    return int(text)
