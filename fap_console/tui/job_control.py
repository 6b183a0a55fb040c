"""JobControl: SIGTSTP and SIGCONT for the console, never acted on inside a signal handler.

textual's driver suspends the terminal from its own SIGTSTP handler, and Python runs a
handler in the main thread at whatever bytecode it interrupted. That handler writes to the
driver's output queue; interrupting the main thread inside that same queue's `put` (every
frame goes through it), its `put` waits for the lock the interrupted one holds: the console
hangs for good, its STOP key with it (`kill -TSTP`: 3 runs in 40 of the suspend test under
load). Its SIGCONT handler restarts the driver the same way, suspended or not.

Here both handlers only schedule a call on the event loop (`call_soon_threadsafe`, which
takes no lock the interrupted code may hold); the app does the suspending there (STOP
first while armed: a stopped console has no STOP key).
"""

from __future__ import annotations

import asyncio
import contextlib
import signal
from collections.abc import Callable
from typing import Any

from .. import signals

JOB_SIGNALS = tuple(getattr(signal, n) for n in ("SIGTSTP", "SIGCONT") if hasattr(signal, n))
"""The job-control signals this platform has (Windows: none)."""


class JobControl:
    """Made in the main thread before textual starts (what each signal had is kept for
    `restore`); `take` puts the console's handlers in place of the driver's."""

    def __init__(self) -> None:
        self._before: dict[int, Any] = {n: signal.getsignal(n) for n in JOB_SIGNALS}
        self._handlers: signals.Handlers | None = None

    def take(
        self,
        loop: asyncio.AbstractEventLoop,
        on_stop: Callable[[], object],
        on_continue: Callable[[], object],
    ) -> None:
        """From now on SIGTSTP runs `on_stop` and SIGCONT `on_continue` on `loop`. Called
        on the main thread once the driver has put its own handlers in place."""
        calls = dict(zip(JOB_SIGNALS, (on_stop, on_continue), strict=True))

        def schedule(number: int) -> None:
            # A loop already closed: the console is ending; nothing left to suspend.
            with contextlib.suppress(RuntimeError):
                loop.call_soon_threadsafe(calls[number])

        self._handlers = signals.install(schedule, keep_ignored=False, signals=JOB_SIGNALS)

    def restore(self) -> None:
        """What each signal had before textual's driver (whose handlers act on a driver
        that is gone once the app has ended)."""
        if self._handlers is not None:
            self._handlers.restore()
            self._handlers = None
        for number, before in self._before.items():
            with contextlib.suppress(ValueError, OSError, TypeError):
                signal.signal(number, before if before is not None else signal.SIG_DFL)
        self._before = {}
