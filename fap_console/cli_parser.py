"""The `fap-console` command line's parser: options at both levels, subcommands, their help."""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path
from typing import NoReturn

from .commands.args import (
    NUMBERS_HELP,
    at_least,
    boot_seconds,
    deadman_seconds,
    port_url,
    seconds,
    servo_number,
    servo_value,
    window,
)
from .config import MAX_WINDOW

PROG = "fap-console"
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130


class UsageExit(SystemExit):
    """argparse found a usage error; `message` is the one line to print."""

    def __init__(self, message: str) -> None:
        super().__init__(EXIT_USAGE)
        self.message = message


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (with where to look), not usage + error."""

    def error(self, message: str) -> NoReturn:
        raise UsageExit(f"{self.prog}: {message} (see '{self.prog} --help')")


SUB = "sub_"
"""Prefix of the dest of a common option given after the subcommand (see `merge_levels`)."""

_VALUED = ("config", "port", "baud", "record", "boot_wait")
_FLAGS = ("debug", "json", "no_record", "share", "no_reset")


def _common(parser: argparse.ArgumentParser, *, board: bool, top: bool) -> None:
    """Options accepted before or after the subcommand.

    After the subcommand they land in their own `sub_*` dests (default
    SUPPRESS), so `merge_levels` can tell `fap-console --port X send` from a
    conflict such as `fap-console --no-record send --record FILE`.
    """
    default = None if top else argparse.SUPPRESS
    flag = False if top else argparse.SUPPRESS
    pre = "" if top else SUB
    group = parser.add_argument_group("common options (before or after the subcommand)")
    group.add_argument(
        "--config", dest=f"{pre}config", metavar="FILE", default=default, help="TOML config file"
    )
    group.add_argument(
        "--debug",
        dest=f"{pre}debug",
        action="store_true",
        default=flag,
        help="show tracebacks and debug logs",
    )
    group.add_argument(
        "--json",
        dest=f"{pre}json",
        action="store_true",
        default=flag,
        help="one JSON object per line on stdout" + (" (with a subcommand)" if top else ""),
    )
    if not board:
        return
    group.add_argument(
        "--port",
        dest=f"{pre}port",
        metavar="URL",
        type=port_url,
        default=default,
        help="device path or pyserial URL (/dev/ttyUSB0, COM3, socket://host:port, fapemu://)",
    )
    group.add_argument(
        "--baud",
        dest=f"{pre}baud",
        metavar="BAUD",
        type=at_least(1, "baud", 4_000_000),
        default=default,
        help="serial speed (default 9600); fapemu:// paces itself at its URL's baud=, not this",
    )
    group.add_argument(
        "--share",
        dest=f"{pre}share",
        action="store_true",
        default=flag,
        help="open a local device even if another program has it open (the board's bytes "
        "are then split between you), and let others open it too; by default that is "
        "refused, naming the program",
    )
    group.add_argument(
        "--boot-wait",
        dest=f"{pre}boot_wait",
        metavar="SECONDS",
        type=boot_seconds,
        default=default,
        help="after opening the port, wait up to this long for the board to answer a read "
        "before the first command (boards that reset when the port opens take 1-2 s; "
        "default 3, or the config's `boot_wait`; 0: no wait)",
    )
    group.add_argument(
        "--no-reset",
        dest=f"{pre}no_reset",
        action="store_true",
        default=flag,
        help="open a local device with DTR and RTS low, so a board that resets on DTR "
        "may not (some USB adapters pulse DTR anyway; no effect on sockets or URLs)",
    )
    rec = group.add_mutually_exclusive_group()
    rec.add_argument(
        "--record",
        dest=f"{pre}record",
        metavar="FILE",
        default=default,
        help="capture every byte to FILE (JSON lines); without --record or --no-record a "
        f"capture is still written, to a new file in {_captures_dir()}/",
    )
    rec.add_argument(
        "--no-record",
        dest=f"{pre}no_record",
        action="store_true",
        default=flag,
        help="write no capture file",
    )


def _captures_dir() -> str:
    from .capture.records import captures_dir

    where = str(captures_dir())
    try:
        home = str(Path.home())
    except (RuntimeError, KeyError):  # no home directory to shorten it to
        return where
    return "~" + where[len(home) :] if where.startswith(home + "/") else where


EPILOG = """\
Every board command writes a capture of every byte (see --record) and prints its
path on stderr; `fap-console decode FILE` shows one.

Output files (--record, --junit, preflight --report, plot -o) go where they are
named, and a folder missing on the way is made (as mkdir -p would). A report
that cannot be written is refused before the board is touched; a capture that
cannot be written is said on stderr, and the command runs without one.

{numbers}

Exit status: 0 success; 1 a runtime failure (port, board, file, a check or
sweep that did not pass); 2 a usage error (a bad port URL too), or the console
started without a terminal; 70 an internal error (failsafe first; the crash
file is named); 130 interrupted (Ctrl-C); 128+N stopped by signal N (143
SIGTERM, 129 SIGHUP; 129 also when the console's terminal went away). Errors
are one line on stderr (--debug adds the traceback); with --json the last line
on stdout is an object with "ok": false and the same "error".
"""


_BOARD_OPTIONS = (
    "--port",
    "--baud",
    "--record",
    "--no-record",
    "--share",
    "--boot-wait",
    "--no-reset",
)
NO_BOARD = {
    "decode": "it reads a capture file and opens no port",
    "ports": "it lists this machine's serial ports and opens none",
    "replay": "it replays a capture file and opens no port",
    "plot": "it reads a capture file and opens no port",
    "captures": "it lists capture files and opens no port",
}


def unrecognized(args: argparse.Namespace, extras: list[str]) -> NoReturn:
    """Report leftover arguments from the subcommand's parser, so its --help is named."""
    parser: argparse.ArgumentParser | None = (
        args.subparsers.get(args.command) if args.command else None
    )
    if parser is None:
        raise UsageExit(f"{PROG}: unrecognized arguments: {' '.join(extras)} (see '{PROG} --help')")
    for flag in extras:
        name = flag.split("=", 1)[0]
        if name in _BOARD_OPTIONS and args.command in NO_BOARD:
            parser.error(f"takes no {name}: {NO_BOARD[args.command]}")
    parser.error(f"unrecognized arguments: {' '.join(extras)}")


def merge_levels(args: argparse.Namespace) -> None:
    """Fold common options given after the subcommand into the top-level ones.

    The same option at both levels with different values, or --record at one
    level and --no-record at the other, is a usage error: silently picking one
    would write (or not write) a capture the user did not ask for.
    """
    from .commands.common import UsageError

    for name in _VALUED:
        if not hasattr(args, SUB + name):
            continue
        before, after = getattr(args, name), getattr(args, SUB + name)
        delattr(args, SUB + name)
        if before is not None and before != after:
            flag = "--" + name.replace("_", "-")
            raise UsageError(
                f"{flag} given twice: {before} before the subcommand, {after} after it; give one"
            )
        setattr(args, name, after)
    for name in _FLAGS:
        if hasattr(args, SUB + name):
            setattr(args, name, getattr(args, name) or getattr(args, SUB + name))
            delattr(args, SUB + name)
    if args.record is not None and args.no_record:
        raise UsageError("--record and --no-record conflict: give one")
    if args.command in NO_BOARD:
        given = [
            flag
            for flag, value in zip(
                _BOARD_OPTIONS,
                (
                    args.port,
                    args.baud,
                    args.record,
                    args.no_record,
                    args.share,
                    args.boot_wait is not None,
                    args.no_reset,
                ),
                strict=True,
            )
            if value
        ]
        if given:
            raise UsageError(f"{args.command} takes no {given[0]}: {NO_BOARD[args.command]}")
    if args.deadman is not None and args.command is not None:
        raise UsageError(f"--deadman is for the terminal console; {args.command} does not take it")
    if args.json and args.command is None:
        raise UsageError("--json needs a subcommand: the terminal console has no JSON output")


WRITE_HELP = (
    "An explicit command is its own intent: it is sent as asked, with no arming. Exit 0 only "
    "when the board echoes it exactly; with no echo the board may still have applied it. "
    "After the echo one fast read (0x06) checks the port is a board, not a loopback. "
)


THROTTLE_HELP = (
    "A servo whose failsafe is 0 (the throttle, by default) is set above it only with --yes, "
    "or a 'y' typed at the prompt; a script without --yes gets exit 2 and nothing is sent. "
)


def _yes(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--yes",
        action="store_true",
        help="set a servo whose failsafe is 0 (the throttle, by default) above it without asking",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog=PROG,
        description=textwrap.fill(
            "Ground-test console for the Flying Android Project's interface board. With no "
            "subcommand, starts the terminal console (on the built-in emulator if no port is "
            "given).",
            78,
        ),
        epilog=EPILOG.format(numbers=textwrap.fill(NUMBERS_HELP, 78)),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _common(parser, board=True, top=True)
    parser.add_argument(
        "--deadman",
        metavar="SECONDS",
        type=deadman_seconds,
        default=None,
        help="terminal console only: while armed, STOP after this many seconds without a key "
        "(default 120, or the config's `deadman`; 0 turns it off)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    parser.set_defaults(subparsers=sub.choices)

    def command(name: str, help: str, *, board: bool = True) -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help, description=help)
        _common(p, board=board, top=False)
        return p

    command("ports", "list serial ports (and the built-in emulator)", board=False)

    p = command("send", "set one servo, check its echo")
    p.add_argument("servo", metavar="SERVO", type=servo_number, help="servo 1-4")
    p.add_argument(
        "value", metavar="VALUE", type=servo_value, help="value 0-255 (or hex 0x00-0xFF)"
    )
    _yes(p)
    p.epilog = WRITE_HELP + THROTTLE_HELP + NUMBERS_HELP

    p = command("fast-write", "set servos 1-3 in one 0x05 frame, check the echo")
    for n in (1, 2, 3):
        p.add_argument(
            f"v{n}", metavar=f"V{n}", type=servo_value, help=f"servo {n} value 0-255 (or 0x00-0xFF)"
        )
    _yes(p)
    p.epilog = WRITE_HELP + THROTTLE_HELP + NUMBERS_HELP

    p = command("read", "read the board's servo values (0x04 each, or 0x06 with --fast)")
    p.add_argument("--fast", action="store_true", help="one 0x06 frame for servos 1-3")
    p.epilog = (
        "In AUTO the board reports what the autopilot last commanded; in MANUAL, the safety "
        "pilot's inputs. Replies that are the requests themselves (a loopback) fail the run; "
        "a fast read of all zeros, which a fresh board also gives, is checked with one more."
    )

    p = command(
        "sweep",
        "servo bench test: from its failsafe value to 0, 0 -> 255 -> 0, back to failsafe; "
        "every echo verified",
    )
    p.add_argument("--servo", type=servo_number, required=True, help="servo 1-4")
    p.add_argument("--step", type=at_least(1, "step", 255), default=1, help="value step (1)")
    p.add_argument(
        "--repeat", type=at_least(1, "repeat"), default=1, help="times through 0 -> 255 -> 0 (1)"
    )
    p.add_argument(
        "--window",
        type=window(MAX_WINDOW),
        default=None,
        help=(
            "frames in flight: auto (the default) starts at 1 and grows while every echo "
            "comes back in order and on time, never over the config's max_in_flight_bytes "
            "(32), back to 1 on any error; N fixes it; 1 = stop-and-wait"
        ),
    )
    p.add_argument(
        "--yes",
        action="store_true",
        help="sweep a servo whose failsafe is 0 (the throttle, by default) without asking",
    )
    p.epilog = (
        "Whatever ends the sweep (the end, a failure, Ctrl-C, SIGTERM, SIGHUP), the servo is "
        "sent its failsafe value (from the config) before the port closes. A servo whose "
        "failsafe is 0 runs to 255 only with --yes, or a 'y' typed at the prompt. The sweep "
        "stops at the first safety pilot refusal (0xFE), after 5 frames in a row with no "
        "valid answer (a timeout, or a reply with a bad checksum), or when the board is "
        "disconnected. Exit 0 only if every frame was verified, "
        "at a rate the wire allows (a faster one means a loopback, or a wrong --baud), and "
        "the failsafe was echoed. A loopback is found before any frame is sent."
    )

    p = command("check", "board self-test: every command and error path, pass/fail table")
    p.add_argument(
        "--junit",
        metavar="FILE",
        help="also write a JUnit XML report to FILE (checked before the board is touched)",
    )
    p.epilog = (
        "Servo commands carry the config's failsafe values. Exit 0 only if every check "
        "passes. After two timeouts in a row the board is taken to be hung and the rest are "
        "not run (JUnit: skipped)."
    )

    from .commands.preflight_args import add_preflight

    add_preflight(command)

    p = command("decode", "show a capture file as decoded frames", board=False)
    p.add_argument("file", metavar="FILE", help="capture file (JSON lines)")
    p.add_argument(
        "--gap",
        type=seconds,
        default=1.0,
        metavar="SECONDS",
        help="report silences longer than this (1.0)",
    )
    p.epilog = (
        "Each reply is timed against the request it answers (the board answers in order; "
        "an echo names its servo and value); a request with no reply is marked 'no reply'. "
        "A last line cut short (a killed run) is noted and skipped; any other bad line is "
        "listed with its number and fails the run (exit 1). A file that is not a capture "
        "is said once."
    )
    from .commands.replay_args import add_commands

    add_commands(command)
    return parser
