"""The console's one way to take SIGINT, SIGTERM and SIGHUP, whoever runs it.

A signal ends the console as its own quit does: the failsafe first if armed, then
exit 128 + N (130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP: what a shell reports
for a process the signal ended). `install` is the one mechanism; its callers use it
in one of two ways:

- The headless commands and the pre-flight: `raising()`. The signal becomes an
  exception in the main thread (`exception_for`: KeyboardInterrupt for SIGINT,
  SystemExit(128 + N) for the others), so the command's `finally` blocks send the
  failsafe and close the port. While `SHIELD.shielded()` is active (the closing
  failsafe going out) it is held instead, so a second Ctrl-C cannot cut the failsafe
  off; the command takes it with `SHIELD.take_held()` once the failsafe is done. A
  signal the process was started ignoring (`nohup` and SIGHUP) stays ignored.
- The TUI: tui/terminal_guard.py installs a handler that only writes the number to
  its wake-up pipe (also made the wake-up fd, which the C-level handler writes in
  whichever thread the signal hit); the guard's own thread sends the failsafe and
  ends the console, because Textual's event loop may be blocked on a terminal nobody
  reads (see there). Every exit signal is taken, ignored or not: a console whose
  terminal went away must end.

`install` returns the `Handlers` it put in place; `restore()` (or leaving them as a
context manager) puts back what each signal had before, so installs nest (the
innermost restored first) and an in-process `main()` (tests, scripts) leaves no
handler behind. Python runs signal handlers in the main thread only, and only there
can they be installed: called from another thread, `install` installs nothing.
"""

from __future__ import annotations

import contextlib
import signal
import threading
from collections.abc import Callable, Iterable, Iterator
from types import FrameType, TracebackType
from typing import Any


def _exit_signals() -> tuple[signal.Signals, ...]:
    names = ("SIGINT", "SIGTERM", "SIGHUP")
    return tuple(getattr(signal, n) for n in names if hasattr(signal, n))


EXIT_SIGNALS = _exit_signals()
"""SIGINT, SIGTERM and SIGHUP, those this platform has (Windows has no SIGHUP)."""


def exit_code(number: int) -> int:
    """The exit status of a console signal `number` ended: 128 + N, as a shell says it."""
    return 128 + number


def name(number: int) -> str:
    """ "SIGTERM" for 15; "signal 99" for a number this platform has no name for."""
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"


class Handlers:
    """What `install` put in place; `restore()` puts back what was there (once)."""

    def __init__(self, previous: dict[int, Any], wakeup: int | None) -> None:
        self._previous = previous
        self._wakeup = wakeup

    @property
    def signals(self) -> tuple[int, ...]:
        """The signals these handlers took (none off the main thread; not a kept SIG_IGN)."""
        return tuple(self._previous)

    def restore(self) -> None:
        if self._wakeup is not None:
            with contextlib.suppress(ValueError, OSError):
                signal.set_wakeup_fd(self._wakeup)
            self._wakeup = None
        for number, previous in self._previous.items():
            # None: a handler not set from Python; the default is the closest there is.
            with contextlib.suppress(ValueError, OSError, TypeError):
                signal.signal(number, previous if previous is not None else signal.SIG_DFL)
        self._previous = {}

    def __enter__(self) -> Handlers:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        self.restore()


def install(
    on_signal: Callable[[int], object],
    *,
    keep_ignored: bool,
    wakeup_fd: int | None = None,
    signals: Iterable[int] = EXIT_SIGNALS,
) -> Handlers:
    """`on_signal(number)` runs, in the main thread, for each of `signals`.

    `keep_ignored`: a signal the process ignores now (SIG_IGN) is left ignored.
    `wakeup_fd`: also made `signal.set_wakeup_fd`'s (written with the signal's number
    by the C-level handler, even while the main thread is blocked); the previous one
    is put back by `restore()`.
    """
    if threading.current_thread() is not threading.main_thread():
        return Handlers({}, None)

    def handler(number: int, frame: FrameType | None) -> None:
        on_signal(number)

    previous: dict[int, Any] = {}
    for number in signals:
        old = signal.getsignal(number)
        if keep_ignored and old is signal.SIG_IGN:
            continue
        signal.signal(number, handler)
        previous[number] = old
    wakeup = None
    if wakeup_fd is not None:
        with contextlib.suppress(ValueError, OSError):
            wakeup = signal.set_wakeup_fd(wakeup_fd, warn_on_full_buffer=False)
    return Handlers(previous, wakeup)


def exception_for(number: int) -> BaseException:
    """What a signal raises in a headless command: Ctrl-C's KeyboardInterrupt, else a
    SystemExit with the signal's exit code (cli.main says "stopped by SIGTERM")."""
    if number == signal.SIGINT:
        return KeyboardInterrupt()
    return SystemExit(exit_code(number))


class Shield:
    """Holds a headless command's signal back while what must not be cut short runs.

    Unshielded, `raise_or_hold` raises at once (in the main thread, between bytecodes:
    the command's `finally` blocks then run). While `shielded()` is active (the
    failsafe going out) the first signal is held instead, and `take_held()` hands it
    over once the failsafe is done, for the command to end as it asks.
    """

    def __init__(self) -> None:
        self._shield = 0
        self._held: BaseException | None = None

    def raise_or_hold(self, exc: BaseException) -> None:
        if self._shield:
            if self._held is None:
                self._held = exc
            return
        raise exc

    @contextlib.contextmanager
    def shielded(self) -> Iterator[None]:
        self._shield += 1
        try:
            yield
        finally:
            self._shield -= 1

    def take_held(self) -> BaseException | None:
        """The signal that arrived while shielded (as its exception), if any; clears it."""
        held, self._held = self._held, None
        return held


SHIELD = Shield()
"""The process's shield: commands use `SHIELD.shielded()` around what must not be cut short."""


def raising(shield: Shield = SHIELD) -> Handlers:
    """SIGINT, SIGTERM and SIGHUP raise `exception_for` in the main thread, or are held by
    `shield` while it is up; a signal ignored at start stays ignored. Restore when done."""
    return install(lambda number: shield.raise_or_hold(exception_for(number)), keep_ignored=True)
