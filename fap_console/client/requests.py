"""One-shot requests for the command line: explicit frames that bypass arming, with futures.

A future is settled outside the client's lock (`settle`): its callbacks are the
caller's code, and must not run while the link thread is held.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import threading
from collections.abc import Iterable
from typing import TYPE_CHECKING

from ..errors import LinkDown, LossKind, RequestTimeout
from ..fault import FaultState
from ..link import Link
from ..protocol import ErrorCode, Reply, Request
from ..scheduler import Origin, Outgoing
from .core import ClientCore
from .matching import parse_raw

REQUEST_GRACE = 30.0
"""Extra seconds a blocking request waits for its future beyond its own deadline
(it may queue behind others); only a stalled link thread ever reaches it."""

Settle = tuple["concurrent.futures.Future[Reply]", Reply | None, BaseException | None]


class Requests:
    """BoardClient's one-shot requests (a part of the facade)."""

    if TYPE_CHECKING:
        port: str
        _lock: threading.RLock
        _core: ClientCore
        _link: Link
        _fault: FaultState
        _closed: bool
        _started: bool
        _futures: set[concurrent.futures.Future[Reply]]
        _unsettled: list[Settle]

        @property
        def faulted(self) -> bool: ...
        def _changed(self) -> None: ...

    def settle(self) -> None:
        """Settle the futures the core answered, outside the lock (call with it released)."""
        with self._lock:
            items, self._unsettled = self._unsettled, []
        for fut, reply, error in items:
            if fut.done():
                continue
            with contextlib.suppress(concurrent.futures.InvalidStateError):  # a fault failed it
                if error is not None:
                    fut.set_exception(error)
                elif reply is not None:
                    fut.set_result(reply)

    # -- one-shot requests (explicit commands: they bypass arming) ---------------
    def submit(
        self, frame: Request, timeout: float | None = None, expect: Iterable[ErrorCode] = ()
    ) -> concurrent.futures.Future[Reply]:
        """Queue `frame` in order with other explicit requests; the future gets its reply.

        The future's result is the reply (an ErrorReply is a value); its
        exception is RequestTimeout, LinkDown or EchoMismatch. `expect`: error answers
        the request is sent to get, counted apart from the board's errors.
        """
        return self._submit(frame, frame.encode(), timeout, expect)

    def request(
        self, frame: Request, timeout: float | None = None, expect: Iterable[ErrorCode] = ()
    ) -> Reply:
        """Send `frame`, wait for its reply and return it (ErrorReply included).

        Raises RequestTimeout, LinkDown, or EchoMismatch (an echo that differs).
        `expect`: as `submit`'s (a mode probe expects 0xFE in MANUAL).
        """
        return self._wait(self._submit(frame, frame.encode(), timeout, expect), timeout)

    def request_raw(
        self, data: bytes, timeout: float | None = None, expect: Iterable[ErrorCode] = ()
    ) -> Reply:
        """Send bytes as they are (deliberately bad frames for `check`); the next reply answers.

        Bytes that make exactly one valid request are treated as that request
        (its echo is verified). `expect`: as `submit`'s (a bad checksum expects 0xFD).
        """
        frame = parse_raw(bytes(data))
        return self._wait(self._submit(frame, bytes(data), timeout, expect), timeout)

    def _submit(
        self,
        frame: Request | None,
        data: bytes,
        timeout: float | None,
        expect: Iterable[ErrorCode] = (),
    ) -> concurrent.futures.Future[Reply]:
        fut: concurrent.futures.Future[Reply] = concurrent.futures.Future()

        def done(reply: Reply | None, error: BaseException | None) -> None:
            # Called by the core under the lock: the future is settled after it is released.
            self._unsettled.append((fut, reply, error))

        queued = False
        with self._lock:
            if self.faulted:
                done(None, LinkDown(self._fault.text(), LossKind.FAULT))
            elif self._closed or not self._started:
                state = "closed" if self._closed else "not started (call start() first)"
                done(None, LinkDown(f"client for {self.port} is {state}"))
            else:
                self._futures.add(fut)
                fut.add_done_callback(self._futures.discard)
                out = Outgoing(Origin.EXPLICIT, frame, data, done, timeout, frozenset(expect))
                self._core.submit(out)
                self._changed()
                queued = True
        self.settle()
        if queued:
            self._link.wake()
        return fut

    def _wait(self, fut: concurrent.futures.Future[Reply], timeout: float | None) -> Reply:
        limit = (timeout if timeout is not None else 1.0) + REQUEST_GRACE
        try:
            return fut.result(timeout=limit)
        except concurrent.futures.TimeoutError:
            raise RequestTimeout(f"no answer from {self.port}: the link is stalled") from None
