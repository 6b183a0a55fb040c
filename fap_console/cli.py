"""The `fap-console` command: the TUI with no subcommand, headless subcommands for scripts and CI.

Exit codes: 0 success, 1 a runtime failure (port, board, file), 2 a usage
error (a bad port URL too, and the console started with no terminal), 70 an internal error (after
the failsafe; a crash file has the traceback), 128+N ended by signal N (129
also when the console's terminal went away), 130 interrupted. Every failure
is one line on stderr; --debug adds the traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import sys
import traceback
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import TYPE_CHECKING

from . import collector
from .cli_parser import (
    EXIT_FAILURE,
    EXIT_INTERRUPTED,
    EXIT_USAGE,
    NO_BOARD,
    PROG,
    UsageExit,
    build_parser,
    merge_levels,
    unrecognized,
)

if TYPE_CHECKING:
    from .commands.common import Output
    from .config import ConsoleConfig

_COMMANDS = {
    "ports": "ports",
    "send": "single",
    "fast-write": "single",
    "read": "single",
    "sweep": "sweep",
    "check": "check",
    "preflight": "preflight",
    "decode": "decode",
    "replay": "replay",
    "plot": "plot",
    "captures": "captures",
}


def _runner(command: str) -> Callable[..., int]:
    # Imported on demand: `decode` never loads serial, and no subcommand loads textual.
    module = importlib.import_module(f".commands.{_COMMANDS[command]}", __package__)
    return module.run


_NO_CONFIG = {"ports"}
"""Commands that read nothing of a config: a bad --config (a shared alias may give one
to every command) is not theirs to fail on."""


def _config(args: argparse.Namespace) -> ConsoleConfig:
    from .config import ConsoleConfig, load_config

    use = args.config and args.command not in _NO_CONFIG
    config = load_config(args.config) if use else ConsoleConfig()
    changes = {}
    if getattr(args, "baud", None):
        changes["baud"] = args.baud
    if getattr(args, "port", None):
        changes["port"] = args.port
    if getattr(args, "window", None):
        changes["window"] = args.window
    if getattr(args, "deadman", None) is not None:
        changes["deadman"] = args.deadman
    if getattr(args, "boot_wait", None) is not None:
        changes["boot_wait"] = args.boot_wait
    if getattr(args, "no_reset", False):
        changes["no_reset"] = True  # an option of the port: it reaches the opener in the config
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
    # --share reaches every port the console opens (a switch too) through the client.
    app = create_app(config.port, config, record=record_arg(args), share=args.share)
    app.run()
    # After the screen is gone; the terminal itself may be gone too (a hang-up).
    with contextlib.suppress(OSError, ValueError):
        if app.close_outcome:
            # Quit while armed: the log that said where the failsafe went is gone.
            print(app.close_outcome, file=sys.stderr)
        # The status line had room only for the end of the path: say it whole.
        for path in app.capture_paths:
            print(f"capture: {path}", file=sys.stderr)
        for failure in app.capture_failures:
            print(f"{PROG}: {failure}", file=sys.stderr)
    fault = app.client.fault
    if fault is not None:
        # The link thread had an internal error (FAULT): the line names the crash file.
        from .link.crash import CRASH_EXIT

        with contextlib.suppress(OSError, ValueError):
            print(f"{PROG}: {fault.line}", file=sys.stderr)
        return app.return_code or CRASH_EXIT
    if app.failsafe_owed:
        # The board may still hold a command nobody stands behind any more: say so.
        with contextlib.suppress(OSError, ValueError):
            print(f"{PROG}: {app.failsafe_owed} at exit", file=sys.stderr)
        return app.return_code or EXIT_FAILURE
    return app.return_code or 0


def _check_port(args: argparse.Namespace, config: ConsoleConfig) -> None:
    """A port URL that can never open is a usage error, said before anything starts."""
    from .link.ports import BadPortURL, url_problem

    if config.port is None or args.command in NO_BOARD:
        return
    problem = url_problem(config.port)
    if problem is None:
        return
    where = f"the port in {args.config}" if args.config and not getattr(args, "port", None) else ""
    raise BadPortURL(config.port, problem, where)


_SCREENS = {None, "replay"}
"""The console's screen (no command) and the replay's: the collector stays held until the
screen's first frame (the app releases it); every other command collects from its start."""


def _run(args: argparse.Namespace, out: Output) -> int:
    if args.command not in _SCREENS:
        collector.release()
    if args.command not in NO_BOARD:
        from .link.ports import register_emulator

        # fapemu:// is a pyserial URL like any other from here on. Not for a command that
        # opens no port: a replay's first screen would wait for the emulator's import.
        register_emulator()
    config = _config(args)
    _check_port(args, config)
    if args.command is None:
        return _tui(args, config)
    return _runner(args.command)(args, config, out)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code (the console script exits with it)."""
    if argv is None:
        # The process's own command line (not a script's or a test's call): no collection
        # until its first screen is up, or its command runs (collector.py).
        collector.hold()
    from .commands.common import Output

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
            unrecognized(args, extras)
        del args.subparsers
        merge_levels(args)
        out = Output(json_mode=args.json)
        if args.debug:
            import logging

            logging.basicConfig(
                level=logging.DEBUG, format="%(relativeCreated)8.1f %(name)s %(message)s"
            )
        code = _run(args, out)
        # A failsafe left owed at exit (said on stderr and in the final JSON) fails a
        # run that would otherwise have passed.
        return EXIT_FAILURE if code == 0 and out.failsafe_owed is not None else code
    except UsageExit as e:
        _fail(e.message, debug=False, prefix=False)
        _json_failure(out, command, e.message)
        return EXIT_USAGE
    except SystemExit as e:
        # argparse exits 0 for --help; the SIGTERM/SIGHUP handlers exit 128 + N
        # once the command's cleanup (a sweep's failsafe, closing the port) ran.
        code = e.code if isinstance(e.code, int) else EXIT_USAGE
        if code > 128:
            from . import signals

            message = f"stopped by {signals.name(code - 128)}"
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
        from .errors import FapError, InternalFault
        from .link.crash import CRASH_EXIT
        from .link.ports import BadPortURL

        if isinstance(e, InternalFault):
            code, message = CRASH_EXIT, str(e)
        elif isinstance(e, UsageError | BadPortURL):
            code, message = EXIT_USAGE, str(e)
        elif isinstance(e, FapError):
            code, message = EXIT_FAILURE, str(e)
        else:
            code = EXIT_FAILURE
            message = f"internal error: {type(e).__name__}: {e} (rerun with --debug for details)"
        _fail(message, debug)
        _json_failure(out, command, message)
        return code
    finally:
        collector.release()  # the command is over (or never showed its screen)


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


def _silence_stdout() -> None:
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


if __name__ == "__main__":
    sys.exit(main())
