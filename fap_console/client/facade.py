"""`BoardClient`: the board client any UI or script uses; thread-safe intents, snapshots, events.

The logic lives in the sans-I/O `ClientCore`; this module runs it on the link
thread (the only code that touches the port), turns intents from any thread
into wake-ups of that thread, records every byte to the capture file, and
offers blocking one-shot requests for the command line.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import dataclasses
import os
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Literal

from ..capture.records import (
    CaptureFailure,
    CaptureUnwritable,
    CaptureWriter,
    default_capture_path,
    expect_text,
)
from ..config import ConsoleConfig
from ..errors import LinkDown, LossKind, NotSent, RequestTimeout
from ..events import ArmChanged, ClientEvent, LinkChanged, Problem, Traffic
from ..link.crash import write_crash_file
from ..link.failsafe import NOT_OPEN, FaultReport, failsafe_frames
from ..link.thread import Link, PortOpener, opener_for
from ..protocol import ErrorCode, Reply, Request
from ..state import ArmState, ErrorKind, LinkState, Silence, Snapshot
from . import process
from .core import ClientCore
from .faults import CLOSE_FAILSAFE_WAIT, FAULT_LOCK_WAIT, REFUSAL, FaultState
from .linkside import LinkSide
from .matching import parse_raw
from .notes import closing_counts, note_of
from .safety import ReadMark
from .scheduler import Origin, Outgoing

EVENT_HISTORY = 4096
"""Events kept for `events_since`; a view that falls further behind skips ahead."""

HAND_OVER = 0.002
"""Seconds an intent (a key's servo write, STOP, arming) waits, GIL released, for the
link thread to serve it, when the window has room for its frame: key -> wire p50
2.95-4.45 -> 2.14-3.02 ms, p99 12.3-17.4 -> 8.5-10.4 ms, three rounds alternated at
load 6-8 (docs/benchmarks.md). Bounded: a link thread that does not serve (a port
reopening) holds a key's handler no longer than this."""

REQUEST_GRACE = 30.0
"""Extra seconds a blocking request waits for its future beyond its own deadline
(it may queue behind others); only a stalled link thread ever reaches it."""

Settle = tuple["concurrent.futures.Future[Reply]", Reply | None, BaseException | None]

Record = str | os.PathLike[str] | None | Literal[False]

"""Problems the capture's bytes cannot show, so the client notes them in it (`_note`)."""


class BoardClient:
    """A client of one board on one port; see the module docstring."""

    def __init__(
        self,
        port: str,
        config: ConsoleConfig = ConsoleConfig(),  # noqa: B008 - frozen, shared default is safe
        *,
        clock: Callable[[], float] = time.monotonic,
        wall_clock: Callable[[], float] = time.time,
        record: Record = None,
        reconnect: bool = True,
        polling: bool | None = None,
        share: bool = False,
        opener: PortOpener | None = None,
    ) -> None:
        """`polling` None: read-back polling on when `config.poll_hz` > 0; False: start
        with it off (nothing but what the caller asks goes out); `set_polling` later.
        `share` (--share): open a local device without the busy check or exclusive
        access. `opener` replaces the port
        opener (`link.open_port` with `share`)."""
        self.port = port
        self.config = config
        self._clock = clock
        self._wall = wall_clock
        self._reconnect = reconnect
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        self._events: deque[ClientEvent] = deque(maxlen=EVENT_HISTORY)
        self._event_count = 0
        self._core = ClientCore(config, self._emit, port, polling=polling)
        self._snap: Snapshot | None = None
        if record is False:
            self._capture_path: Path | None = None
        elif record is None:
            self._capture_path = default_capture_path(port, wall_clock())
        else:
            self._capture_path = Path(record)
        self._capture: CaptureWriter | None = None
        self._capture_failure: CaptureFailure | None = None
        """Why the capture could not be made or stopped (reported once, as it happens)."""
        self._notes: deque[tuple[float, dict[str, object]]] = deque(maxlen=32)
        """Capture notes waiting for the first bytes (`_note`)."""
        self._fault = FaultState(config, port)
        self._futures: set[concurrent.futures.Future[Reply]] = set()
        """Explicit requests not yet answered, failed at once by a fault (not by the core)."""
        self._unsettled: list[Settle] = []
        """Futures the core answered under the lock, settled once it is released."""
        self._link = Link(
            port,
            LinkSide(
                self._lock,
                self._core,
                clock,
                wall_clock,
                self._record,
                self._changed,
                self.settle,
                retrying=lambda: reconnect and not self._closed,
            ),
            opener=opener if opener is not None else opener_for(share, config.no_reset),
            baud=config.baud,
            reconnect=reconnect,
            failsafe=failsafe_frames(config),
            on_fault=self._faulted,
        )
        self._watcher: Callable[[], None] | None = None
        self._watch_every = False
        self._watch_readbacks = True
        self._watch_key: tuple[object, ...] | None = None
        self._view_events = 0
        """Events other than Traffic so far (each one is news a view shows)."""
        self._started = False
        self._closed = False
        """close() began: intents are refused from here on."""
        self._close_sent = False
        """close() put a failsafe on its way (armed, or one still owed)."""
        self._close_done = False

    # -- life cycle ---------------------------------------------------------------
    def start(self) -> None:
        """Open the capture file and start the link thread; nothing here raises.

        A capture file that cannot be made leaves capture off: `capture_failure`
        says why, and so does a CONSOLE problem event (the board is still driven).
        """
        with self._lock:
            if self._started:
                return
            self.open_capture()
            self._started = True
        process.started(self)
        self._link.start()

    def open_capture(self) -> None:
        """Make the capture file's directory and check it (`start` does it too); idempotent.

        A view calls it before `start` to name the capture before the link's first
        event. Never raises: see `start`.
        """
        with self._lock:
            made = self._capture is not None or self._capture_failure is not None
            if self._capture_path is None or made:
                return
            try:
                # Lazy: a run whose port never opens leaves no empty file behind.
                self._capture = CaptureWriter(self._capture_path, lazy=True)
            except CaptureUnwritable as e:
                self._capture_failed(e.failure, self._wall())
            self._snap = None  # the capture path is part of it
            self._changed()

    def close(self) -> str | None:
        """The failsafe first if armed or still owed (a bounded wait for the board's
        answer), then close; idempotent, and a close cut short (a second Ctrl-C) is
        finished by the next call (the atexit one).

        Returns, when it sent the failsafe, the one line that says where it went
        and whether the board confirmed it ("failsafe sent to PORT before closing:
        confirmed by the board"; also the last ArmChanged event), else None. What
        is still owed after it is in `snapshot().owed`.
        """
        with self._lock:
            if self._close_done:
                return None
            first = not self._closed
            self._closed = True
            started = self._started
            if first and not self.faulted:
                try:
                    self._close_sent = self._core.close_failsafe(self._clock(), self._wall())
                    self._changed()
                except Exception as error:  # the core broke: the link's minimal path takes over
                    self._internal_error(error)
        self.settle()
        if self.faulted:
            self._close_done = True
            return self._close_after_fault(started)
        if started and self._close_sent:
            self._link.wake()
            deadline = time.monotonic() + CLOSE_FAILSAFE_WAIT
            with self._cond:
                while not self.faulted and self._link.running and not self._core.failsafe_settled():
                    left = deadline - time.monotonic()
                    if left <= 0:
                        break
                    self._cond.wait(left)
        if self.faulted:  # the link thread broke while the failsafe was going out
            self._close_done = True
            return self._close_after_fault(started)
        self._link.stop()
        with self._lock:
            self._close_done = True
            outcome = None
            try:
                self._core.fail_all(
                    LinkDown(f"client for {self.port} is closed"), Silence.CLOSED, self._wall()
                )
                outcome = self._core.failsafe_outcome if self._close_sent else None
            except Exception as error:  # the port is closed already: only the record is left
                closed = "nothing more sent: the port was closed already"
                self._faulted(
                    FaultReport(error, closed, write_crash_file("client", error), "client")
                )
            if self._capture is not None:
                c = self._core
                counts = closing_counts(c.tx_frames, c.rx_frames, c.errors, c.closed_by_client)
                self._capture.close(self._wall(), counts)
                self._check_capture(self._wall())
            self._changed()
        self.settle()
        process.closed(self)
        report = self._fault.report
        return outcome if report is None else report.line

    @property
    def faulted(self) -> bool:
        """An internal error stopped this client (link FAULT): it sends nothing any more."""
        return self._fault.active

    @property
    def fault(self) -> FaultReport | None:
        """How the link thread contained an internal error, once it has."""
        return self._fault.report

    def __enter__(self) -> BoardClient:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def capture_path(self) -> Path | None:
        return self._capture_path

    @property
    def capture_failure(self) -> CaptureFailure | None:
        """Why the capture file could not be made or stopped being written, if it did."""
        with self._lock:
            return self._capture_failure

    @property
    def capture_records(self) -> int:
        """Records written to the capture file in full (0 with capture off)."""
        return self._capture.records if self._capture is not None else 0

    # -- intents (any thread; each waits at most HAND_OVER for the link thread) -----
    def arm(self) -> None:
        """Arm from the failsafe values, which are sent first (a known starting point)."""
        self._intent(lambda now, wall: self._core.arm_now(now, wall), "cannot arm")

    def disarm(self) -> None:
        self._intent(lambda now, wall: self._core.disarm(now, wall), "disarm: already DISARMED")

    def stop(self) -> None:
        """STOP: failsafe values ahead of everything queued, then disarm."""
        self._intent(
            lambda now, wall: self._core.stop(now, wall),
            "STOP: nothing more sent (the failsafe went out at the fault)",
        )

    def set_servo(self, servo: int, value: int) -> bool:
        """Ask for servo 1-4 at `value` (latest wins); False when refused (disarmed)."""
        return bool(
            self._intent(
                lambda now, wall: self._core.set_servo(servo, value, now, wall),
                f"servo {servo} = {value} not sent",
            )
        )

    def watch_operator(self, seconds: float) -> None:
        """A person at a terminal stands behind this client (the TUI): armed and no
        `operator()` call for `seconds`, it STOPs (0: off, the default). Checked on the
        link thread, so a UI that cannot run (its terminal stalled) still STOPs."""
        with self._lock:
            if not self.faulted:
                self._core.watch_operator(seconds)
                self._changed()

    def operator(self) -> None:
        """The person did something (a key, a click, a paste): the dead-man starts again."""
        with self._lock:
            if not self.faulted:
                self._core.operator(self._clock())

    def cancel_queued_writes(self, reason: str) -> None:
        """Explicit writes still queued (not yet on the wire) are never sent: their
        futures fail with NotSent(`reason`). Those on the wire keep their outcome."""
        error = NotSent(reason)
        self._intent(lambda now, wall: self._core.cancel_queued_writes(error), "not cancelled")

    def set_fast_write(self, on: bool) -> None:
        """Servo 1-3 changes go out as one 0x05 frame."""
        self._intent(lambda now, wall: self._core.set_fast_write(on), "fast write not changed")

    def read_once(self) -> None:
        """One read-back now (0x06 for servos 1-3, 0x04 for servo 4)."""
        self._intent(lambda now, wall: self._core.read_once(), "read not sent")

    def set_polling(self, on: bool) -> None:
        self._intent(lambda now, wall: self._core.set_polling(on, now), "polling not changed")

    # -- observation --------------------------------------------------------------
    def snapshot(self) -> Snapshot:
        """The client's state now (immutable; `seq` grows on every change)."""
        with self._lock:
            if not self.faulted:
                try:
                    snap = self._snap
                    if snap is None or snap.seq != self._core.seq:
                        failure = self._capture_failure
                        made = self._capture is not None or failure is not None
                        path = str(self._capture_path) if made else None
                        snap = self._core.snapshot(self._clock(), path)
                        if failure is not None:
                            snap = dataclasses.replace(snap, capture_failed=failure.reason)
                        self._snap = snap
                    self._fault.good = snap
                    return snap
                except Exception as error:  # a broken core must not take a view down
                    self._internal_error(error)
            return self._fault.snapshot()

    def events_since(self, cursor: int) -> tuple[int, list[ClientEvent]]:
        """Events after `cursor` (start with 0) and the cursor to pass next time.

        History is bounded: a caller that fell further behind than the history
        gets the oldest events still kept.
        """
        with self._lock:
            total = self._event_count
            oldest = total - len(self._events)
            start = max(cursor, oldest)
            if start >= total:
                return total, []
            events = list(self._events)[start - oldest :]
            return total, events

    def watch_changes(
        self, callback: Callable[[], None] | None, *, every: bool = False, readbacks: bool = True
    ) -> None:
        """Call `callback` when what a view shows may have changed, so the view need not
        poll `snapshot()`: on any thread, under the client's lock, so it must only hand
        the news on (post a message, set an event), never block or call the client.

        Not for the traffic's own figures (the counts, the wire share, a round trip,
        Traffic events: a view shows those at its own pace, e.g. once a second) unless
        `every`, nor for a new read-back value unless `readbacks`; a new event of any
        other kind, a fault, or any other change of the snapshot calls it. None: no
        more calls."""
        with self._lock:
            self._watcher, self._watch_every, self._watch_key = callback, every, None
            self._watch_readbacks = readbacks
            self._changed()

    def wait_for(self, predicate: Callable[[Snapshot], bool], timeout: float) -> Snapshot:
        """Block until `predicate(snapshot)` holds; RequestTimeout after `timeout` seconds."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while True:
                snap = self.snapshot()
                if predicate(snap):
                    return snap
                left = deadline - time.monotonic()
                if left <= 0:
                    raise RequestTimeout(
                        f"state not reached within {timeout:g} s "
                        f"(link {snap.link}, {snap.control}, {snap.arm})"
                    )
                self._cond.wait(left)

    # -- settling futures, and one-shot requests (explicit: they bypass arming) ---------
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
        self,
        frame: Request,
        timeout: float | None = None,
        expect: Iterable[ErrorCode] = (),
        read_at: ReadMark | None = None,
    ) -> Reply:
        """Send `frame`, wait for its reply and return it (ErrorReply included).

        Raises RequestTimeout, LinkDown, or EchoMismatch (an echo that differs).
        `expect`: as `submit`'s (a mode probe expects 0xFE in MANUAL). `read_at`: for a
        probe re-sending values read from the board, `read_mark` just before they were
        read; a failsafe owed since then, or while they were read, raises NotSent (nothing
        sent: those values could move a servo).
        """
        return self._wait(self._submit(frame, frame.encode(), timeout, expect, read_at), timeout)

    @property
    def read_mark(self) -> ReadMark:
        """Take it just before reading values a probe will re-send (`request`'s `read_at`)."""
        with self._lock:
            return self._core.read_mark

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
        read_at: ReadMark | None = None,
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
                self._core.submit(out, read_at)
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

    # -- an internal error, contained (faults.py keeps the record and the snapshot) -----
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

    # -- internals ----------------------------------------------------------------
    def _intent(self, action: Callable[[float, float], object], refused: str) -> object:
        with self._lock:
            if self.faulted:
                self._emit(Problem(self._now_wall(), ErrorKind.REFUSED, f"{refused}: {REFUSAL}"))
                self._fault.changed()
                self._changed()
                return False
            if self._closed:
                # After close nothing may reach the wire; say so instead of failing silently.
                self._emit(Problem(self._wall(), ErrorKind.REFUSED, "client is closed"))
                self._changed()
                return False
            result = action(self._clock(), self._wall())
            self._changed()
            # With the window full the frame goes after the reply anyway: no hand-over,
            # and a burst of intents is still one wake (latest value wins).
            hand_over = HAND_OVER if self._core.window_free else 0.0
        self.settle()
        self._link.wake(hand_over)
        return result

    def _emit(self, event: ClientEvent) -> None:
        self._events.append(event)
        self._event_count += 1
        if not isinstance(event, Traffic):
            self._view_events += 1
        self._note(event)

    def _note(self, event: ClientEvent | None) -> None:
        """Record what the bytes do not show, for `replay` (notes.py): a record with no
        bytes, so `decode` and older readers pass over it. Notes wait until the first
        bytes are recorded (a run that never talked to a board leaves no file; `_record`
        calls this with None to write them first). After an internal error nothing is
        noted, and a note that raises is one more internal error, contained."""
        cap = self._capture
        if cap is None or self.faulted:
            return
        notes = self._notes
        line = note_of(event, self.port, self.config.baud)
        if line is not None and event is not None:
            notes.append((event.t, line))
        if event is not None and not cap.records:
            return  # nothing on the wire yet
        try:
            while notes:
                t, extra = notes.popleft()
                cap.write(t, "rx", b"", **extra)
        except Exception as error:
            self._internal_error(error)

    def _changed(self) -> None:
        self._cond.notify_all()
        watcher = self._watcher
        if watcher is None:
            return
        core = self._core
        if self._watch_every:
            key: tuple[object, ...] = (core.seq, self._view_events, self.faulted)
        else:
            key = (core.view_seq, self._view_events, self.faulted)
            if self._watch_readbacks:
                key += tuple(core.control_rules.readback)
        if key != self._watch_key:
            self._watch_key = key
            watcher()

    def _record(
        self, direction: Literal["tx", "rx"], data: bytes, wall: float, judged: float | None
    ) -> None:
        cap = self._capture
        if cap is None:
            return
        self._note(None)  # the notes made before the first bytes, first
        # Why each frame went out (poll, write, failsafe...) and the error answers it was
        # sent to get (a replay counts those apart too), which the bytes do not say.
        unsent = self._core.unsent if direction == "tx" else []
        extra: dict[str, object] = {}
        if judged is not None:
            # Deadlines passed since they were last judged (then): a replay judges these
            # bytes by then, as the console did, not by their own time.
            extra["judged"] = round(judged, 6)
        if unsent:
            extra["origin"] = [o.origin.value for o in unsent]
            expect = [expect_text(o.expect) for o in unsent]
            if any(expect):
                extra["expect"] = expect
        cap.write(wall, direction, data, **extra)
        self._check_capture(wall)

    def _check_capture(self, wall: float) -> None:
        cap = self._capture
        if cap is not None and cap.failure is not None and self._capture_failure is None:
            self._capture_failed(cap.failure, wall)

    def _capture_failed(self, failure: CaptureFailure, wall: float) -> None:
        """Once: a console problem (logged, counted), and the snapshot says so."""
        self._capture_failure = failure
        self._core.console_problem(wall, failure.message)
