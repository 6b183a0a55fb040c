"""TerminalGuard: the console's way out when a signal or a lost terminal ends it, never starved.

The console must end with the failsafe on SIGTERM, SIGHUP and SIGINT in every
state, and when its terminal goes away (the pty's other side closed: an SSH
link dropped). Textual cannot be relied on for either:

- its input thread spins on end of input (read() returning b"" is skipped, not
  an exit) and turns EIO into a panic with exit 1;
- its output goes through a writer thread with a bounded queue: a terminal
  nobody reads fills up, write() blocks, the queue fills and the event loop
  blocks in `Queue.put`. A handler added with `loop.add_signal_handler` then
  never runs, because it waits for that loop.

So the guard is a thread of its own, blocked in poll() on a pipe and on the
terminal's descriptors. A signal's C-level handler writes its number to the
pipe (`signal.set_wakeup_fd`, in whichever thread takes the signal), and the
Python-level handler does too (both installed by fap_console/signals.py, the
console's one signal mechanism); a hang-up shows as POLLHUP/POLLERR/POLLNVAL on
the terminal, which poll() reports without reading a byte of input. Either way
the guard sends the failsafe through the BoardClient (whose link thread does
not depend on the UI), asks the app to exit, and if the process is still
alive `FORCE_AFTER` seconds later (the main thread stuck on a dead terminal)
restores the terminal's modes and ends it with `os._exit`.
Nothing here imports textual: the CLI uses `refusal` before loading it.
"""

from __future__ import annotations

import contextlib
import os
import select
import sys
import threading
from collections.abc import Callable, Iterable
from typing import IO, Any

from .. import signals

HANGUP_EXIT = 129
"""Exit status when the terminal went away: 128 + SIGHUP (1 on every POSIX system),
what a shell reports for a console the hang-up signal ended."""

FORCE_AFTER = 0.75
"""Seconds, after the failsafe, the app has to exit by itself before the guard ends
the process (the main thread blocked writing to a terminal nobody reads)."""

NO_TERMINAL = (
    "fap-console needs a terminal; over SSH use ssh -t; headless commands: fap-console --help"
)


def refusal(streams: Iterable[IO[Any] | None] | None = None, term: str | None = None) -> str | None:
    """The one line to exit with when the console has no terminal to run on, else None.

    `streams`: stdin, stdout and stderr (textual draws on stderr); `term`: $TERM.
    A pipe or file on any of them (`ssh host fap-console` without -t, a cron job,
    `fap-console < script`) would give a console whose STOP key waits for Enter or
    whose screen nobody sees; TERM=dumb cannot draw it.
    """
    if streams is None:
        streams = (sys.__stdin__, sys.__stdout__, sys.__stderr__)
    if term is None:
        term = os.environ.get("TERM", "")
    for stream in streams:
        try:
            tty = stream is not None and os.isatty(stream.fileno())
        except (OSError, ValueError, AttributeError):
            tty = False
        if not tty:
            return NO_TERMINAL
    if term.strip().lower() == "dumb":
        return (
            "fap-console: the terminal type TERM=dumb is not supported (the console needs "
            "cursor movement); set TERM (e.g. TERM=xterm-256color); headless commands: "
            "fap-console --help"
        )
    return None


def _terminal_fds() -> list[int]:
    if sys.platform == "darwin":
        # macOS poll() does not support terminals (POLLNVAL at once): there the
        # hang-up comes as the SIGHUP the kernel sends the controlling terminal's
        # session, handled like any signal.
        return []
    fds: list[int] = []
    for stream in (sys.__stdin__, sys.__stdout__, sys.__stderr__):
        with contextlib.suppress(OSError, ValueError, AttributeError):
            fd = stream.fileno()  # type: ignore[union-attr]  # None: AttributeError, suppressed
            if fd not in fds and os.isatty(fd):
                fds.append(fd)
    return fds


class TerminalGuard:
    """Ends the console on a signal or a hang-up, failsafe first; see the module docstring.

    `failsafe()` closes the client (failsafe if armed; thread-safe, idempotent);
    `request_exit(code)` asks the app to exit (thread-safe, non-blocking).
    `start()` and `stop()` run on the main thread (Python's signal rules).
    """

    def __init__(
        self,
        failsafe: Callable[[], object],
        request_exit: Callable[[int], object],
        *,
        fds: Iterable[int] | None = None,
        force_after: float = FORCE_AFTER,
    ) -> None:
        self._failsafe = failsafe
        self._request_exit = request_exit
        self._fds = list(fds) if fds is not None else _terminal_fds()
        self._force_after = force_after
        self._handlers: signals.Handlers | None = None
        self._read, self._write = os.pipe()
        os.set_blocking(self._write, False)
        self._stopping = False
        self._ending = threading.Lock()
        self._thread = threading.Thread(target=self._run, name="terminal-guard", daemon=True)
        self._attrs = self._terminal_modes()
        self.reason: str | None = None
        """What ended the console ("SIGTERM", "hang-up"), once something did."""

    def _terminal_modes(self) -> list[Any] | None:
        """The terminal's modes before textual changes them, to put back on a forced exit."""
        try:
            import termios

            return termios.tcgetattr(self._fds[0]) if self._fds else None
        except Exception:  # noqa: BLE001 - ImportError (Windows), termios.error
            return None

    def start(self) -> TerminalGuard:
        # Every exit signal, even one ignored at start: the console must end. The
        # C-level handler also writes to the pipe, in the thread the signal hit.
        self._handlers = signals.install(self._on_signal, keep_ignored=False, wakeup_fd=self._write)
        self._thread.start()
        return self

    def stop(self) -> None:
        """Put the previous handlers back; the watch ends (unless it is already ending
        the console, which then finishes)."""
        if self._handlers is not None:
            self._handlers.restore()
            self._handlers = None
        self._stopping = True
        with contextlib.suppress(OSError):
            os.write(self._write, b"\0")

    def _on_signal(self, number: int) -> None:
        # Main thread, between bytecodes: only a byte to the guard, never a lock
        # the interrupted code may hold.
        with contextlib.suppress(OSError):
            os.write(self._write, bytes([number & 0xFF]))

    def _run(self) -> None:
        if not hasattr(select, "poll"):  # Windows: signals only, no hang-up watch
            while True:
                data = os.read(self._read, 64)
                if self._handle(data):
                    return
        poller = select.poll()
        poller.register(self._read, select.POLLIN)
        for fd in self._fds:
            poller.register(fd, 0)  # no input read here: only HUP, ERR, NVAL come back
        while True:
            for fd, mask in poller.poll():
                if fd == self._read:
                    if self._handle(os.read(self._read, 64)):
                        return
                elif mask & (select.POLLHUP | select.POLLERR | select.POLLNVAL):
                    if not self._stopping:
                        self._end(HANGUP_EXIT, "hang-up", gone=True)
                    return

    def _handle(self, data: bytes) -> bool:
        """True when the watch is over."""
        numbers = [n for n in data if n in signals.EXIT_SIGNALS]
        if numbers and not self._stopping:
            self._end(signals.exit_code(numbers[0]), signals.name(numbers[0]), gone=self._gone())
            return True
        return self._stopping

    def _gone(self) -> bool:
        """The terminal hung up already (a SIGHUP from a dropped SSH link)."""
        if not hasattr(select, "poll") or not self._fds:
            return False
        poller = select.poll()
        for fd in self._fds:
            poller.register(fd, 0)
        with contextlib.suppress(OSError):
            return any(
                m & (select.POLLHUP | select.POLLERR | select.POLLNVAL) for _, m in poller.poll(0)
            )
        return True

    def _end(self, code: int, reason: str, *, gone: bool) -> None:
        if not self._ending.acquire(blocking=False):
            return
        self.reason = reason
        with contextlib.suppress(BaseException):  # the exit below happens whatever failed
            self._failsafe()
        if not gone:
            # A live terminal: let the app restore it and exit with `code` itself.
            with contextlib.suppress(BaseException):
                self._request_exit(code)
            threading.Event().wait(self._force_after)
        # Still alive: the main thread is stuck (a terminal nobody reads) or the
        # terminal is gone. Nothing may be written to it; put its modes back.
        self._restore_modes()
        os._exit(code)

    def _restore_modes(self) -> None:
        if self._attrs is None or not self._fds:
            return
        try:
            import termios

            # TCSANOW: TCSADRAIN would wait for output nobody reads.
            termios.tcsetattr(self._fds[0], termios.TCSANOW, self._attrs)
        except Exception:  # noqa: BLE001 - termios.error, OSError: the terminal is gone
            pass
