"""The sessions a console had: switching ports (o), and the capture file each one wrote."""

from __future__ import annotations

import contextlib
import time
from pathlib import Path
from typing import TYPE_CHECKING

from ..client.messages import owed_words
from ..events import ArmChanged
from ..state import ArmState, LinkState
from .screens.confirm import SwitchConfirm
from .screens.ports import BUILTIN, PortPicker
from .session import Opener, Session

FAILSAFE_WAIT = 3.0
"""Seconds to wait for the old port's answer to its STOP before switching all the same."""


def stop_outcome(client: ClientView, cursor: int, timeout: float) -> str | None:
    """The client's line on how the STOP after `cursor` went (its failsafe confirmed or
    not), once it has one, or None after `timeout` seconds."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        cursor, events = client.events_since(cursor)
        for e in events:
            if isinstance(e, ArmChanged) and e.failsafe is not None and e.failsafe.final:
                return e.reason
        time.sleep(0.02)
    return None


if TYPE_CHECKING:
    from ..client import ClientView
    from ..config import ConsoleConfig
    from .widgets.errorlog import ErrorLog
    from .widgets.mode import ModeBar
    from .widgets.traffic import TrafficPane


if TYPE_CHECKING:
    from textual.app import App

    _Base = App[None]
else:
    _Base = object


class PortSwitching(_Base):
    """A part of ConsoleApp: its sessions, one per port used."""

    _stopped_for_switch: int | None = None
    """The events cursor of a STOP made to switch ports, until the switch."""

    if TYPE_CHECKING:
        session: Session
        _sessions: list[Session]
        _opener: Opener
        _cursor: int
        _seq: int | None
        _shown_readbacks: tuple[int | None, ...] | None
        _modebar: ModeBar
        _errorlog: ErrorLog
        _trafficpane: TrafficPane

        @property
        def config(self) -> ConsoleConfig: ...
        @property
        def client(self) -> ClientView: ...
        def action_stop(self) -> None: ...
        def note(self, message: str) -> None: ...
        def _drain_events(self) -> None: ...
        def refresh_from_client(self) -> None: ...
        def _start_client(self) -> None: ...

    @property
    def capture_paths(self) -> list[Path]:
        """Every capture file this console wrote in full (one per port used), oldest first:
        never one that failed or holds nothing (see `capture_failures`)."""
        written = (
            s.client.capture_path
            for s in self._sessions
            if s.client.capture_failure is None and s.client.capture_records
        )
        return [p for p in dict.fromkeys(written) if p is not None and p.exists()]

    @property
    def capture_failures(self) -> list[str]:
        """Why each capture that could not be made or stopped did (one line each)."""
        failures = (s.client.capture_failure for s in self._sessions)
        return list(dict.fromkeys(f.message for f in failures if f is not None))

    @property
    def capture_path(self) -> Path | None:
        """The capture file of the last port used, if one was written (for the CLI to
        print after the console exits: the status line has no room for all of it)."""
        paths = self.capture_paths
        return paths[-1] if paths else None

    def _note_capture(self) -> None:
        """Name the capture (or say why there is none) before the link's first event."""
        self.client.open_capture()
        path = self.client.capture_path
        if path is not None and self.client.capture_failure is None:
            self.note(f"capture: {path}")

    def action_pick_port(self) -> None:
        if self.client.snapshot().link is LinkState.FAULT:
            # A new port would be a fresh client on the same broken code: restart instead.
            self.note("cannot switch ports after an internal error (FAULT): restart the console")
            return
        if isinstance(self.screen, (PortPicker, SwitchConfirm)):
            return
        if self.client.snapshot().arm is ArmState.ARMED:
            self.push_screen(SwitchConfirm(self.config, self.session.label), self._stop_then_pick)
            return
        self.push_screen(PortPicker(), self._picked)

    def _stop_then_pick(self, yes: bool | None) -> None:
        """Armed: STOP this port first (its failsafe), then pick the next one."""
        if not yes:
            if yes is not None:  # None: STOP closed the question
                self.note(f"still on {self.session.label} (only y switches while ARMED)")
            return
        self._stopped_for_switch = self.client.events_since(0)[0]
        self.note(f"STOP before another port: the failsafe values to {self.session.label}")
        self.action_stop()
        self.push_screen(PortPicker(), self._picked)

    def _picked(self, port: str | None) -> None:
        stopped, self._stopped_for_switch = self._stopped_for_switch, None
        if port is None:
            return
        from ..errors import FapError

        try:
            session = self._opener(None if port == BUILTIN else port)
        except (FapError, ValueError, OSError) as error:
            self.note(f"cannot use {port or 'the built-in emulator'}: {error}")
            return
        if stopped is None:
            if not self.client.snapshot().owed:
                self._switch_to(session)
                return
            # DISARMED, but a failsafe is still owed (the link was lost while armed): the
            # old port gets it, and the log says how that went, before the new port says
            # anything, as after a STOP.
            self.note(f"closing {self.session.label} first: its failsafe is owed")
            old_session = self.session

            def close_then_switch() -> None:
                lines = _closed(old_session)
                with contextlib.suppress(RuntimeError):  # the console quit meanwhile
                    self.call_from_thread(self._switch_to, session, lines)

            self.run_worker(close_then_switch, thread=True, exit_on_error=False)
            return
        old = self.client

        def after_the_stop() -> None:
            # The old port's answer to its STOP goes in the log before the new port says
            # anything (waiting for it may take seconds: never on the UI thread).
            stop_outcome(old, stopped, FAILSAFE_WAIT)
            with contextlib.suppress(RuntimeError):  # the console quit meanwhile
                self.call_from_thread(self._switch_to, session)

        self.run_worker(after_the_stop, thread=True, exit_on_error=False)

    def _switch_to(self, session: Session, closed: list[str] | None = None) -> None:
        """Make `session` the console's; `closed`: the old one is closed already, and
        these are its closing lines (else it is closed after the switch, off this thread)."""
        self._drain_events()  # what the old port said so far, before the switch
        for line in closed or ():
            self.note(line)
        old, self.session = self.session, session
        self._sessions.append(session)
        self._cursor, self._seq, self._shown_readbacks = 0, None, None
        self._modebar.set_port(session.label, emulator=session.emulator, aliases=session.aliases)
        self._errorlog.aliases = session.aliases
        self._trafficpane.reset()
        self.note(f"switched to {session.label}")
        self._note_capture()
        self._start_client()
        self.refresh_from_client()  # the badges are the new port's at once, not the old's
        if closed is not None:
            return

        def close_old() -> None:
            for line in _closed(old):
                with contextlib.suppress(RuntimeError):  # the console quit meanwhile
                    self.call_from_thread(self.note, line)

        self.run_worker(close_old, thread=True, exit_on_error=False)


def _closed(session: Session) -> list[str]:
    """Close `session` (its failsafe first, if owed); the lines that say how that went.
    Closing may wait for a failsafe echo: never on the UI thread."""
    outcome = session.close()
    owed = owed_words(session.client.snapshot().owed)
    return [
        line
        for line in (outcome, f"{owed} on {session.label}, left behind" if owed else None)
        if line
    ]
