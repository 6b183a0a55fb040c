"""Line-based control of a running board (stdin of `fap-emulator`): parse a line, apply it.

    mode manual | mode auto          rc 10,20,30,40 | rc drift
    fault drop 3 | fault drop all    fault corrupt 5 | fault garbage 2
    fault split 0.002                fault latency 0.05 | fault NAME off
    fault clear                      status | help | quit

Each accepted line returns one short confirmation; a bad line raises
`ControlError` with a one-line message and changes nothing.
"""

from __future__ import annotations

from .board import Board, describe
from .faults import FAULT_NAMES, format_fault
from .options import OptionError, parse_fault, parse_mode, parse_rc

HELP = (
    "commands: mode auto|manual; rc V1,V2,V3,V4|drift; "
    f"fault {'|'.join(FAULT_NAMES)} VALUE|off; fault clear; status; help; quit"
)


class ControlError(ValueError):
    """A control line that cannot be applied; the message says why, in one line."""


class Quit(Exception):
    """The `quit` line: the server should stop."""


def handle(board: Board, line: str) -> str | None:
    """Apply one control line to `board`; the confirmation, or None for a blank line."""
    words = line.split()
    if not words:
        return None
    cmd, args = words[0].lower(), words[1:]
    try:
        if cmd == "quit":
            _arity(cmd, args, 0)
            raise Quit
        if cmd == "status":
            _arity(cmd, args, 0)
            return "status " + describe(board.status())
        if cmd == "help":
            return HELP
        if cmd == "mode":
            _arity(cmd, args, 1, "auto|manual")
            mode = parse_mode(args[0])
            board.set_mode(mode)
            return f"mode {mode}"
        if cmd == "rc":
            _arity(cmd, args, 1, "V1,V2,V3,V4|drift")
            rc = parse_rc(args[0])
            board.set_rc(rc)
            return "rc drift" if rc is None else "rc " + ",".join(map(str, rc))
        if cmd == "fault":
            return _fault(board, args)
    except OptionError as e:
        raise ControlError(str(e)) from None
    raise ControlError(f"unknown command {words[0]!r} ({HELP})")


def _arity(cmd: str, args: list[str], n: int, usage: str = "") -> None:
    if len(args) != n:
        raise ControlError(f"usage: {cmd} {usage}".rstrip())


def _fault(board: Board, args: list[str]) -> str:
    if args and args[0].lower() == "clear":
        _arity("fault clear", args[1:], 0)
        board.clear_faults()
        return "fault clear"
    if len(args) != 2:
        raise ControlError(f"usage: fault {'|'.join(FAULT_NAMES)} VALUE|off, or fault clear")
    name = args[0].lower()
    value = parse_fault(name, args[1])
    board.set_fault(name, value)
    return f"fault {name} {format_fault(name, value)}"
