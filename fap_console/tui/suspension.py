"""Suspending: the console stopped by SIGTSTP and resumed by SIGCONT, STOP first if armed.

A stopped console reads no key: while it is stopped the board would go on driving the
last values with no STOP anywhere. So a SIGTSTP while ARMED is a STOP first, and the
console stops once the board has answered it (or after `SUSPEND_WAIT` seconds without
an answer: the log then says the failsafe is not confirmed). The terminal is handed
back with textual's public `App.suspend()`, on the event loop: job_control.py says why
never from the signal handler.
"""

from __future__ import annotations

import asyncio
import os
import signal
from typing import TYPE_CHECKING, ClassVar

from textual.app import SuspendNotSupported
from textual.message import Message

from ..state import ArmState
from .job_control import JobControl
from .port_switch import stop_outcome

SUSPEND_WAIT = 1.5
"""Seconds a suspend waits for the board's answer to its STOP (as closing does)."""

if TYPE_CHECKING:
    from textual.app import App

    from ..client import ClientView

    _Base = App[None]
else:
    _Base = object


class Suspending(_Base):
    """A part of ConsoleApp: job control (SIGTSTP, SIGCONT) on a real terminal."""

    class Asked(Message):
        """A SIGTSTP came (posted from the event loop, never from the handler)."""

    DRIVES: ClassVar[bool]
    _suspend_asked = False
    """A SIGTSTP is being acted on: another one before the console stopped is the same."""

    if TYPE_CHECKING:
        stopped_since: int | None

        @property
        def client(self) -> ClientView: ...
        def action_stop(self) -> None: ...
        def note(self, message: str) -> None: ...
        def refresh_from_client(self) -> None: ...

    def take_job_control(self, job: JobControl) -> None:
        """Put the console's SIGTSTP and SIGCONT handlers in place of textual's driver's
        (on mount, on the main thread, the driver made already)."""
        job.take(asyncio.get_running_loop(), self._stop_signalled, self._continue_signalled)

    def _stop_signalled(self) -> None:
        if not self._suspend_asked:
            self._suspend_asked = True
            self.post_message(self.Asked())

    def _continue_signalled(self) -> None:
        # A SIGCONT with no suspend of ours (`kill -STOP` then `-CONT`): the terminal
        # kept the console's modes, but another program may have drawn on it meanwhile.
        self.refresh(repaint=True, layout=True)

    async def on_suspending_asked(self, _message: Asked) -> None:
        try:
            if self.DRIVES and self.client.snapshot().arm is ArmState.ARMED:
                self.note("SIGTSTP while ARMED: STOP before the console stops")
                self.action_stop()
                cursor = self.stopped_since or 0
                # The answer lands in the log as the STOP's own line; waiting never
                # holds the UI thread.
                await asyncio.to_thread(stop_outcome, self.client, cursor, SUSPEND_WAIT)
            self.note("stopped by SIGTSTP (fg or SIGCONT resumes)")
            self.refresh_from_client()
            try:
                with self.suspend():
                    os.kill(os.getpid(), signal.SIGSTOP)
            except SuspendNotSupported:
                self.note("SIGTSTP ignored: this terminal cannot hand the screen back")
                return
            self.note("resumed")
        finally:
            self._suspend_asked = False
