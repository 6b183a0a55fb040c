"""How a BoardClient contains an internal error (see fault.py): FAULT, futures failed, a close
that does not call the core."""

from __future__ import annotations

import concurrent.futures
import contextlib
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING

from ..capture import CaptureWriter
from ..crash import write_crash_file
from ..errors import LinkDown, LossKind
from ..events import ArmChanged, ClientEvent, LinkChanged, Problem
from ..fault import NOT_OPEN, FaultReport, FaultState
from ..link import Link
from ..protocol import Reply
from ..state import ArmState, ErrorKind, LinkState
from . import process
from .core import ClientCore

CLOSE_FAILSAFE_WAIT = 1.5
"""Seconds `close()` waits for the failsafe frames to be answered before closing anyway
(long enough for all four to go out one by one even if every echo times out)."""

FAULT_LOCK_WAIT = 1.0
"""Seconds the fault report waits for the client's lock; after that it goes on without it
(the failsafe is on the wire already: only the words are left)."""


class Faults:
    """BoardClient's fault containment (a part of the facade)."""

    if TYPE_CHECKING:
        _lock: threading.RLock
        _cond: threading.Condition
        _core: ClientCore
        _link: Link
        _fault: FaultState
        _capture: CaptureWriter | None
        _futures: set[concurrent.futures.Future[Reply]]
        _wall: Callable[[], float]

        @property
        def faulted(self) -> bool: ...
        def _changed(self) -> None: ...
        def _emit(self, event: ClientEvent) -> None: ...

    def _close_after_fault(self, started: bool) -> str:
        """Close without the core: the link already sent the failsafe (or says why not)."""
        if started:
            deadline = time.monotonic() + CLOSE_FAILSAFE_WAIT
            while self._fault.report is None and self._link.running and time.monotonic() < deadline:
                with self._cond:
                    self._cond.wait(0.01)  # the link thread is writing the failsafe
        self._link.stop()
        with contextlib.suppress(Exception):
            if self._capture is not None:
                self._capture.close()
        self._fail_futures()
        process.closed(self)
        return self._fault.text()

    def _now_wall(self) -> float:
        try:
            return self._wall()
        except Exception:  # the injectable clock is one more thing that may be broken
            return time.time()

    def _internal_error(self, error: BaseException) -> None:
        """An internal error outside the link thread (a core call from a view or close()):
        the link thread contains it (failsafe straight to the port); if it is not
        running, nothing can go on the wire and the report says so."""
        if self.faulted:
            return
        self._fault.error = error
        self._fault.changed()
        if self._link.running:
            self._link.fail(error)
        else:
            self._faulted(FaultReport(error, NOT_OPEN, write_crash_file("client", error), "client"))

    def _faulted(self, report: FaultReport) -> None:
        """The link contained an internal error (called on the link thread, or above)."""
        got = self._lock.acquire(timeout=FAULT_LOCK_WAIT)
        try:
            wall = self._now_wall()
            good = self._fault.good
            was_armed = good is not None and good.arm is ArmState.ARMED
            with contextlib.suppress(Exception):
                was_armed = was_armed or self._core.arm is ArmState.ARMED
            self._fault.report = report
            self._fault.changed()
            self._emit(LinkChanged(wall, LinkState.FAULT, report.detail))
            self._emit(Problem(wall, ErrorKind.INTERNAL, report.line))
            if was_armed:
                self._emit(
                    ArmChanged(
                        wall, ArmState.DISARMED, "internal error: nothing more is sent; restart"
                    )
                )
            if got:
                self._changed()
        finally:
            if got:
                self._lock.release()
        self._fail_futures()

    def _fail_futures(self) -> None:
        got = self._lock.acquire(timeout=FAULT_LOCK_WAIT)
        try:
            futures, self._futures = list(self._futures), set()
        finally:
            if got:
                self._lock.release()
        for fut in futures:  # outside the lock: their callbacks are the callers'
            with contextlib.suppress(concurrent.futures.InvalidStateError):
                fut.set_exception(LinkDown(self._fault.text(), LossKind.FAULT))
