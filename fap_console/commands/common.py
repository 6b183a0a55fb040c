"""What every subcommand shares: output (text or JSON lines), progress bars, opening the board."""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import sys
from collections.abc import Callable, Iterator
from dataclasses import replace
from typing import TYPE_CHECKING, Any, TextIO

from .. import display_text, signals
from ..config import ConsoleConfig
from ..errors import FapError

if TYPE_CHECKING:
    from rich.console import Console

    from ..client import BoardClient


OPEN_TIMEOUT = 10.0
"""Seconds to wait for a port to open (a slow rfc2217:// server, a USB adapter waking)."""


class CommandFailed(FapError):
    """The command ran but its outcome is a failure (exit 1); the message says what failed."""


class UsageError(Exception):
    """The command line asks for something impossible (exit 2), found after parsing."""


class Output:
    """Where results go: JSON objects one per line with --json, text and tables without.

    stdout carries results only; notes (the capture path) go to stderr so
    `--json` output stays machine-readable.

    A capture that failed is the console's trouble, not the board's: the final
    object gets `"capture_error"` beside `"ok"`, which stays about the board.
    """

    def __init__(self, json_mode: bool, out: TextIO | None = None, err: TextIO | None = None):
        self.json = json_mode
        self.out = out if out is not None else sys.stdout
        self.err = err if err is not None else sys.stderr
        self._console: Console | None = None
        self.partial: dict[str, Any] | None = None
        """The command's fields for its final object should it fail: the entry point
        adds "ok": false and "error" (the same line as on stderr) and prints it."""
        self.finished = False
        """The command's final object (see `result`) is out."""
        self.capture_error: str | None = None
        """Why the capture file could not be made or stopped (set when the client closes)."""
        self.failsafe_owed: dict[str, Any] | None = None
        """The failsafe left owed when the client closed (`messages.owed_fields`): the
        final object says it under "failsafe", and the exit code is not 0."""

    def result(self, obj: dict[str, Any]) -> None:
        """The command's final JSON object (only with --json); at most one per run."""
        if self.capture_error is not None:
            obj = {**obj, "capture_error": self.capture_error}
        if self.failsafe_owed is not None:
            mine = obj.get("failsafe")
            extra = mine if isinstance(mine, dict) else {} if mine is None else {"line": mine}
            obj = {**obj, "failsafe": {**extra, **self.failsafe_owed}}
            if obj.get("ok") is True:  # the exit code says it too (not 0)
                obj = {**obj, "ok": False, "error": f"{self.failsafe_owed['why']} at exit"}
        self.emit(obj)
        self.finished = True

    def emit(self, obj: dict[str, Any]) -> None:
        """One JSON object on one line (only with --json)."""
        if self.json:
            # Strings from a capture or config may hold a bidi override or a C1 control.
            self.out.write(display_text.json_escape(json.dumps(obj, ensure_ascii=False)) + "\n")
            self.out.flush()

    def line(self, text: str = "") -> None:
        """A line of human-readable text (only without --json)."""
        if not self.json:
            self.out.write(text + "\n")
            self.out.flush()

    def note(self, text: str) -> None:
        self.err.write(text + "\n")
        self.err.flush()

    @property
    def console(self) -> Console:
        """A rich console on stdout, for tables (plain text when stdout is not a terminal)."""
        if self._console is None:
            from rich.console import Console

            self._console = Console(file=self.out, highlight=False)
        return self._console

    @property
    def interactive(self) -> bool:
        isatty = getattr(self.out, "isatty", None)
        return not self.json and bool(isatty and isatty())

    @contextlib.contextmanager
    def progress(self, total: int, label: str) -> Iterator[Callable[[int], None]]:
        """Yields `advance(n)`; a rich progress bar only when a person is watching."""
        if not self.interactive:
            yield _no_progress
            return
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

        with Progress(
            "[progress.description]{task.description}",
            BarColumn(),
            MofNCompleteColumn(),
            TimeRemainingColumn(),
            console=self.console,
            transient=True,
        ) as bar:
            task = bar.add_task(label, total=total)
            yield functools.partial(bar.advance, task)


def _no_progress(n: int = 1) -> None:
    """No bar to advance: nobody is watching."""


def is_terminal(stream: object) -> bool:
    """Is `stream` a terminal a person types at? (False for pipes, files, pytest's stand-ins.)"""
    try:
        return bool(stream.isatty())  # type: ignore[attr-defined]  # no isatty: AttributeError, caught
    except (AttributeError, OSError, ValueError):
        return False


def ask_yes_no(question: str) -> bool:
    """Ask on stderr, read one line from stdin; only "y" or "yes" is a yes."""
    sys.stderr.write(question)
    sys.stderr.flush()
    try:
        answer = sys.stdin.readline()
    except (OSError, ValueError):
        answer = ""
    if not answer.endswith("\n"):
        sys.stderr.write("\n")  # end of input: keep the next line off the prompt
    return answer.strip().lower() in ("y", "yes")


def confirm_full_travel(why: str, question: str, declined: str) -> None:
    """A servo whose failsafe is 0 (a throttle, a release) goes above it only when asked.

    `--yes` skips this; without it a person at a terminal is asked `question`
    (only y or yes goes on; else CommandFailed `declined`), and a script gets
    a usage error: exit 2 before the port is even opened.
    """
    if not is_terminal(sys.stdin):
        raise UsageError(f"{why}: add --yes to confirm")
    if not ask_yes_no(f"{why}. {question} [y/N] "):
        raise CommandFailed(declined)


def resolve_port(args: argparse.Namespace, config: ConsoleConfig) -> str:
    """--port, else the config file's port; a headless command never guesses a board."""
    port = getattr(args, "port", None) or config.port
    if not port:
        raise UsageError(
            "no port given: use --port URL (a device such as /dev/ttyUSB0, or fapemu:// for the "
            "built-in emulator), or set port in the --config file"
        )
    return port


def port_hint(port: str, message: str) -> str:
    """The link's one-line open error, with the hint that fits this kind of port.

    A refused network connection means nothing listens there. (The link's own
    lines already say what a local device needs: its group, who holds it.)
    """
    scheme = port.split("://", 1)[0].lower() if "://" in port else ""
    if scheme in ("socket", "rfc2217") and "refused" in message.lower():
        return f"{message}; is the emulator (fap-emulator --tcp) or the server running?"
    return message


def latency_note(client: Any) -> str | None:
    """The client's one line about round trips far over the wire's time, if it said one."""
    from ..events import Problem
    from ..state import ErrorKind

    for event in client.events_since(0)[1]:
        if isinstance(event, Problem) and event.kind is ErrorKind.SLOW:
            return event.message
    return None


def record_arg(args: argparse.Namespace) -> Any:
    """The client's `record` argument: a path, False for --no-record, None for the default."""
    if getattr(args, "no_record", False):
        return False
    return getattr(args, "record", None)


@contextlib.contextmanager
def open_client(
    args: argparse.Namespace, config: ConsoleConfig, out: Output
) -> Iterator[BoardClient]:
    """A started BoardClient on the chosen port, closed (failsafe first if armed) on exit.

    Headless commands do not reconnect: a board that goes away fails the run
    with a one-line reason instead of hanging it. Once it is closed, stderr says
    where the capture is, or why there is none or only part of one (and so does
    the final JSON object); a capture failure never changes the exit code.
    """
    from ..client import BoardClient
    from ..errors import PortError
    from ..state import LinkState

    port = resolve_port(args, config)
    # Headless commands are explicit requests only: read-back polling (poll_hz 0
    # turns it off from the first byte) would share the wire with the requests
    # and skew a sweep's timing.
    quiet = replace(config, poll_hz=0.0)
    client = BoardClient(
        port, quiet, record=record_arg(args), reconnect=False, share=bool(args.share)
    )
    # A signal ends the command as an exception in the main thread (see signals.py);
    # the handlers must not outlive it (main() is called in-process by tests, scripts).
    handlers = signals.raising()
    try:
        client.start()
        # The link opens the port on its own thread; a port that will not open
        # is reported here, in the link's own words, before any request.
        snap = client.wait_for(lambda s: s.link is not LinkState.CONNECTING, OPEN_TIMEOUT)
        if snap.link is LinkState.DISCONNECTED:
            raise PortError(port_hint(port, snap.link_detail or f"could not open {port}"))
        if snap.link is LinkState.WAITING:
            # The board did not answer the boot wait's first read; requests wait for it.
            out.note(snap.link_detail)
        yield client
    finally:
        # A second Ctrl-C while the closing failsafe goes out is held until it is
        # answered (or the bounded wait ends), then acted on, unless something else
        # already ends the command.
        ending = sys.exc_info()[1]
        with signals.SHIELD.shielded():
            client.close()
        held = signals.SHIELD.take_held()
        handlers.restore()
        _capture_outcome(client, out)
        _debt_outcome(client, out)
        fault = client.fault
        if fault is not None:
            # An internal error outranks whatever the command made of it (a failed
            # request, a lost link): exit 70 with the line naming the crash file.
            from ..errors import InternalFault

            raise InternalFault(fault.line)
        if held is not None and ending is None:
            raise held


def _debt_outcome(client: BoardClient, out: Output) -> None:
    """A failsafe left owed at exit: one line on stderr, the final object, the exit code."""
    from ..client.messages import owed_fields, owed_words

    owed = client.snapshot().owed
    if owed:
        out.failsafe_owed = owed_fields(owed)
        out.note(f"fap-console: {owed_words(owed)} at exit")


def _capture_outcome(client: BoardClient, out: Output) -> None:
    """`capture: PATH` only for a file that was written in full and holds something."""
    failure = client.capture_failure
    if failure is not None:
        out.capture_error = failure.message
        out.note(f"fap-console: {failure.message}")
    elif client.capture_path is not None and client.capture_records:
        out.note(f"capture: {client.capture_path}")
