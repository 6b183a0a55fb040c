"""The `fap-console` command: the TUI with no subcommand, headless subcommands for scripts and CI.

Exit codes: 0 success, 1 a runtime failure (port, board, file), 2 a usage
error (and the console started with no terminal), 70 an internal error (after
the failsafe; a crash file has the traceback), 128+N ended by signal N (129
also when the console's terminal went away), 130 interrupted. Every failure
is one line on stderr; --debug adds the traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import sys
import textwrap
import traceback
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from .commands.args import (
    NUMBERS_HELP,
    at_least,
    deadman_seconds,
    port_url,
    seconds,
    servo_number,
    servo_value,
)

if TYPE_CHECKING:
    from .commands.common import Output
    from .config import ConsoleConfig

PROG = "fap-console"
EXIT_FAILURE = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

MAX_WINDOW = 8  # same bound as a config file's `window`


class _UsageExit(SystemExit):
    """argparse found a usage error; `message` is the one line to print."""

    def __init__(self, message: str) -> None:
        super().__init__(EXIT_USAGE)
        self.message = message


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (with where to look), not usage + error."""

    def error(self, message: str) -> NoReturn:
        raise _UsageExit(f"{self.prog}: {message} (see '{self.prog} --help')")


SUB = "sub_"
"""Prefix of the dest of a common option given after the subcommand (see `_merge_levels`)."""

_VALUED = ("config", "port", "baud", "record")
_FLAGS = ("debug", "json", "no_record", "share")


def _common(parser: argparse.ArgumentParser, *, board: bool, top: bool) -> None:
    """Options accepted before or after the subcommand.

    After the subcommand they land in their own `sub_*` dests (default
    SUPPRESS), so `_merge_levels` can tell `fap-console --port X send` from a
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
    from .capture import captures_dir

    where = str(captures_dir())
    try:
        home = str(Path.home())
    except (RuntimeError, KeyError):  # no home directory to shorten it to
        return where
    return "~" + where[len(home) :] if where.startswith(home + "/") else where


EPILOG = """\
Every board command writes a capture of every byte (see --record) and prints its
path on stderr; `fap-console decode FILE` shows one.

{numbers}

Exit status: 0 success; 1 a runtime failure (port, board, file, a check or
sweep that did not pass); 2 a usage error, or the console started without a
terminal; 70 an internal error (failsafe first; the crash file is named);
130 interrupted (Ctrl-C); 128+N stopped by signal N (143 SIGTERM, 129 SIGHUP;
129 also when the console's terminal went away). Errors are one line on
stderr (--debug adds the traceback); with --json the last line on stdout is
an object with "ok": false and the same "error".
"""


_BOARD_OPTIONS = ("--port", "--baud", "--record", "--no-record", "--share")
_NO_BOARD = {
    "decode": "it reads a capture file and opens no port",
    "ports": "it lists this machine's serial ports and opens none",
}


def _unrecognized(args: argparse.Namespace, extras: list[str]) -> NoReturn:
    """Report leftover arguments from the subcommand's parser, so its --help is named."""
    parser: argparse.ArgumentParser | None = (
        args.subparsers.get(args.command) if args.command else None
    )
    if parser is None:
        raise _UsageExit(
            f"{PROG}: unrecognized arguments: {' '.join(extras)} (see '{PROG} --help')"
        )
    for flag in extras:
        name = flag.split("=", 1)[0]
        if name in _BOARD_OPTIONS and args.command in _NO_BOARD:
            parser.error(f"takes no {name}: {_NO_BOARD[args.command]}")
    parser.error(f"unrecognized arguments: {' '.join(extras)}")


def _merge_levels(args: argparse.Namespace) -> None:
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
    if args.command in _NO_BOARD:
        given = [
            flag
            for flag, value in zip(
                _BOARD_OPTIONS,
                (args.port, args.baud, args.record, args.no_record, args.share),
                strict=True,
            )
            if value
        ]
        if given:
            raise UsageError(f"{args.command} takes no {given[0]}: {_NO_BOARD[args.command]}")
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
        type=at_least(1, "window", MAX_WINDOW),
        default=None,
        help="frames in flight (default: the config's, 1 = stop-and-wait)",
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
        "answer, or when the board is disconnected. Exit 0 only if every frame was verified, "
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
    return parser


_COMMANDS = {
    "ports": "ports",
    "send": "single",
    "fast-write": "single",
    "read": "single",
    "sweep": "sweep",
    "check": "check",
    "decode": "decode",
}


def _runner(command: str) -> Callable[..., int]:
    # Imported on demand: `decode` never loads serial, and no subcommand loads textual.
    module = importlib.import_module(f".commands.{_COMMANDS[command]}", __package__)
    return module.run


def _config(args: argparse.Namespace) -> ConsoleConfig:
    from .config import ConsoleConfig, load_config

    config = load_config(args.config) if args.config else ConsoleConfig()
    changes = {}
    if getattr(args, "baud", None):
        changes["baud"] = args.baud
    if getattr(args, "port", None):
        changes["port"] = args.port
    if getattr(args, "window", None):
        changes["window"] = args.window
    if getattr(args, "deadman", None) is not None:
        changes["deadman"] = args.deadman
    return replace(config, **changes) if changes else config


def _tui(args: argparse.Namespace, config: ConsoleConfig) -> int:
    from .tui.terminal_guard import refusal

    # Before textual or a port: with no terminal there is no STOP key and no screen.
    refused = refusal()
    if refused is not None:
        _fail(refused, debug=False, prefix=False)
        return EXIT_USAGE

    from .commands.common import record_arg
    from .tui.app import create_app

    # No port anywhere: create_app starts on its built-in emulator (fapemu://).
    app = create_app(config.port, config, record=record_arg(args))
    app.run()
    # After the screen is gone; the terminal itself may be gone too (a hang-up).
    with contextlib.suppress(OSError, ValueError):
        # The status line had room only for the end of the path: say it whole.
        for path in app.capture_paths:
            print(f"capture: {path}", file=sys.stderr)
        for failure in app.capture_failures:
            print(f"{PROG}: {failure}", file=sys.stderr)
    fault = app.client.fault
    if fault is not None:
        # The link thread had an internal error (FAULT): the line names the crash file.
        from .crash import CRASH_EXIT

        with contextlib.suppress(OSError, ValueError):
            print(f"{PROG}: {fault.line}", file=sys.stderr)
        return app.return_code or CRASH_EXIT
    return app.return_code or 0


def _run(args: argparse.Namespace, out: Output) -> int:
    config = _config(args)
    from . import ports

    # Process-wide, as the link opens the port on its own thread (and the TUI may
    # switch ports); undone so an in-process main() does not leak it to the next.
    ports.share_ports(args.share)
    try:
        if args.command is None:
            return _tui(args, config)
        return _runner(args.command)(args, config, out)
    finally:
        ports.share_ports(False)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (the console script exits with it)."""
    from .commands.common import Output
    from .ports import register_emulator

    register_emulator()  # fapemu:// is a pyserial URL like any other from here on
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    debug = "--debug" in argv
    # Until the arguments are parsed, a usage error is answered in JSON if asked for.
    out = Output(json_mode="--json" in argv)
    command = next((a for a in argv if a in _COMMANDS), None)
    try:
        args, extras = parser.parse_known_args(argv)
        command = args.command
        if extras:
            _unrecognized(args, extras)
        del args.subparsers
        _merge_levels(args)
        out = Output(json_mode=args.json)
        if args.debug:
            import logging

            logging.basicConfig(
                level=logging.DEBUG, format="%(relativeCreated)8.1f %(name)s %(message)s"
            )
        return _run(args, out)
    except _UsageExit as e:
        _fail(e.message, debug=False, prefix=False)
        _json_failure(out, command, e.message)
        return EXIT_USAGE
    except SystemExit as e:
        # argparse exits 0 for --help; the SIGTERM/SIGHUP handlers exit 128 + N
        # once the command's cleanup (a sweep's failsafe, closing the port) ran.
        code = e.code if isinstance(e.code, int) else EXIT_USAGE
        if code > 128:
            message = f"stopped by {_signal_name(code - 128)}"
            _fail(message, debug=False)
            _json_failure(out, command, message)
        return code
    except KeyboardInterrupt:
        _fail("interrupted", debug)
        _json_failure(out, command, "interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader went away (`| head`): not an error worth a message.
        _silence_stdout()
        return EXIT_FAILURE
    except Exception as e:
        from .commands.common import UsageError
        from .crash import CRASH_EXIT
        from .errors import FapError, InternalFault

        if isinstance(e, InternalFault):
            code, message = CRASH_EXIT, str(e)
        elif isinstance(e, UsageError):
            code, message = EXIT_USAGE, str(e)
        elif isinstance(e, FapError):
            code, message = EXIT_FAILURE, str(e)
        else:
            code = EXIT_FAILURE
            message = f"internal error: {type(e).__name__}: {e} (rerun with --debug for details)"
        _fail(message, debug)
        _json_failure(out, command, message)
        return code


def _json_failure(out: Output, command: str | None, message: str) -> None:
    """With --json, every failure ends in one object: the command's own fields, ok, error."""
    if not out.json or out.finished:
        return
    with contextlib.suppress(OSError, ValueError):
        out.result({"command": command, **(out.partial or {}), "ok": False, "error": message})


def _fail(message: str, debug: bool, prefix: bool = True) -> None:
    if debug:
        traceback.print_exc()
    sys.stderr.write(f"{PROG}: {message}\n" if prefix else f"{message}\n")
    sys.stderr.flush()


def _signal_name(number: int) -> str:
    import signal

    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"


def _silence_stdout() -> None:
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())
