"""The serial link: open any port or pyserial URL, and one thread that owns it.

Every port goes through `serial.serial_for_url`, so a device path, `socket://`,
`rfc2217://`, `loop://` and the emulator's `fapemu://` are all the same to the
console. The link thread is the only code that touches an open port: it writes
what its handler hands it, reads with `read(in_waiting or 1)` and a short
timeout, turns any kind of link loss into a `link_down` call (never a
traceback), and reopens the same path with backoff.
"""

from __future__ import annotations

import contextlib
import errno
import functools
import os
import re
import select
import selectors
import threading
from collections.abc import Callable
from typing import Any, Protocol
from urllib.parse import urlsplit

import serial

try:
    from serial.serialposix import Serial as _PosixSerial

    _SELECTABLE: tuple[type, ...] = (_PosixSerial,)
    """Port classes a selector can wait on: pyserial's POSIX ports (a device, a pty)."""
except ImportError:  # pragma: no cover - Windows
    _SELECTABLE = ()


from ..errors import LossKind, PortError
from . import ports
from .crash import write_crash_file
from .failsafe import NOT_OPEN, SENT, FaultReport, write_failed
from .ports import is_url

try:  # POSIX only; on Windows link loss arrives as SerialException/OSError
    import termios

    _TermiosError: type[BaseException] = termios.error
except ImportError:  # pragma: no cover - Windows
    _TermiosError = OSError

LINK_ERRORS: tuple[type[BaseException], ...] = (serial.SerialException, OSError, _TermiosError)
"""What a lost link raises from read/write/in_waiting: an unplugged USB adapter
(SerialException "device reports readiness to read but returned no data", EIO),
a closed pseudo-terminal, a closed socket."""

READ_TIMEOUT = 0.02
"""Seconds a read waits for a byte on a port with no file descriptor to wait on
(`loop://`, `socket://`, `fapemu://`): the link thread's tick when nothing arrives.
Intents do not wait for it: they wake the thread with `cancel_read()`. A port with
one (a device, a pty) is waited on with a selector for as long as the handler's
`next_service()` says, and woken through a pipe of the link's own."""

BACKOFF = (0.05, 0.1, 0.2, 0.5, 1.0)
"""Seconds between reopen attempts; the last value repeats."""

MINIMAL_WRITE_TIMEOUT = 0.5
"""Seconds the minimal path's failsafe write may take: a stalled socket or pty (nobody
reading the other end) must not hold the fault report, or the process, for ever."""


_OPEN_PREFIX = re.compile(r"^(could not open (port )?\S+: ?)+", re.IGNORECASE)


def _open_error(url: str, e: BaseException) -> PortError:
    """The one-line message for a port that would not open."""
    code = getattr(e, "errno", None)
    text = str(e)
    if code == errno.ENOENT or "No such file or directory" in text:
        return PortError(f"no such port {url}; {ports.ports_hint()}")
    if code == errno.EACCES or "Permission denied" in text:
        return PortError(ports.permission_message(url))
    if code == errno.EISDIR or "Is a directory" in text:
        return PortError(f"could not open {url}: it is a directory, not a serial port")
    if code == errno.ENOTTY or "Inappropriate ioctl" in text:
        return PortError(
            f"could not open {url}: it is not a serial port (it takes no serial settings)"
        )
    if (
        code in (errno.EBUSY, errno.EAGAIN, errno.EWOULDBLOCK)
        or "exclusively lock" in text
        or "busy" in text.lower()
    ):
        return PortError(
            f"port {url} is busy: another program has it open exclusively; close that program"
        )
    reason = text.splitlines()[0] if text else type(e).__name__
    # pyserial and URL handlers repeat "could not open <port>:"; say it once.
    reason = _OPEN_PREFIX.sub("", reason) or reason
    if is_url(url) and ("url" in text.lower() or "expected a string in the form" in text):
        # The URL handler rejected the URL itself (a bad option, a malformed address).
        return PortError(f"bad port URL {url}: {reason}")
    return PortError(f"could not open {url}: {reason}")


_NEEDS_HOST_PORT = ("socket", "rfc2217")


def _check_url(url: str) -> None:
    """Catch what pyserial reports badly: socket:// and rfc2217:// need HOST:PORT."""
    scheme = url.split("://", 1)[0].lower()
    if scheme not in _NEEDS_HOST_PORT:
        return
    try:
        parts = urlsplit(url)
        port = parts.port
    except ValueError:
        port = None
        parts = None
    if parts is None or not parts.hostname or port is None:
        raise PortError(f"bad port URL {url}: expected {scheme}://HOST:PORT")


PortOpener = Callable[[str, int], serial.Serial]
"""Opens a port URL at a baud: `open_port`, or a test's own."""


def opener_for(share: bool, no_reset: bool = False) -> PortOpener:
    """`open_port` with --share and --no-reset given explicitly."""
    return functools.partial(open_port, share=share, no_reset=no_reset)


def open_port(
    url: str,
    baud: int = 9600,
    timeout: float = READ_TIMEOUT,
    *,
    share: bool = False,
    no_reset: bool = False,
) -> serial.Serial:
    """Open a device path or pyserial URL at `baud` 8N1; raise PortError with one line.

    A local device another program has open is refused, naming it; otherwise
    it is opened with `exclusive=True` (flock) and TIOCEXCL, so nothing else
    can open it while we hold it. `share` (--share, passed down from the
    command line through BoardClient) skips all three. `rfc2217://` URLs get
    what ser2net needs (see `ports.rfc2217_url`). `baud` 0 means "unpaced" to the console's
    timing; the port itself is then opened at 9600. `no_reset` (--no-reset)
    opens a local device with DTR and RTS already low, so a board that resets
    on DTR may stay up (some USB adapters pulse DTR at open anyway; sockets and
    URLs have no such lines and are opened as they are).
    """
    if not isinstance(url, str) or not url.strip():
        raise PortError("no port given: name a device (e.g. /dev/ttyUSB0) or a URL (fapemu://)")
    kwargs: dict[str, Any] = {
        "baudrate": baud if baud > 0 else 9600,
        "bytesize": serial.EIGHTBITS,
        "parity": serial.PARITY_NONE,
        "stopbits": serial.STOPBITS_ONE,
        "timeout": timeout,
    }
    target = url
    local = not is_url(url)
    stale = ports.stale_link(url) if local else None
    if stale is not None:
        raise PortError(stale)
    if not local:
        _check_url(url)
        target = ports.rfc2217_url(url)
    elif not share:
        busy = ports.holders(url)
        if busy:
            raise PortError(ports.busy_message(url, busy, ports.vid_pid_of(url)))
        kwargs["exclusive"] = True
    if local and no_reset:
        kwargs["do_not_open"] = True
    try:
        port = serial.serial_for_url(target, **kwargs)
        if not port.is_open:
            # pyserial applies dtr/rts set before open() as the port opens.
            port.dtr = False
            port.rts = False
            port.open()
    except ValueError as e:
        text = str(e)
        if "protocol" in text and "not known" in text:
            scheme = url.split("://", 1)[0]
            return_error = PortError(
                f"bad port URL {url}: unknown scheme {scheme!r} "
                "(use a device path, fapemu://, socket://, rfc2217:// or loop://)"
            )
        else:
            return_error = PortError(f"bad port URL {url}: {text.splitlines()[0] if text else e}")
        raise return_error from None
    except LINK_ERRORS as e:
        raise _open_error(url, e) from None
    if local and not share:
        ports.hold_exclusively(port)
    return port


class LinkHandler(Protocol):
    """What the link thread calls; every call comes from the link thread."""

    def link_up(self) -> None:
        """The port is open (first time or after a reconnect)."""

    def link_down(self, detail: str, kind: LossKind) -> None:
        """The port is closed or would not open; `detail` is one line saying why, `kind` which."""

    def received(self, data: bytes) -> None:
        """Bytes read from the port."""

    def service(self, waiting: Callable[[], bytes]) -> bytes:
        """Called after every read and every wake: bytes to write now (may be empty).
        `waiting()` reads what is already at the port, without waiting: the handler asks
        for it after reading its clock and before judging any deadline by it."""

    def next_read(self) -> tuple[float, int]:
        """Seconds the thread may wait for a byte before `service()` is due again, and
        how many bytes to read at once once one came (the rest of a reply: fewer wake-ups
        for the same bytes, since `received` can do nothing with part of a frame)."""

    def sent(self, data: bytes) -> None:
        """`data` was written to the port."""


class _Injected(BaseException):
    """Carries a failure handed to `Link.fail` out of the loop (never mistaken for a link
    loss, even when it is an OSError)."""

    def __init__(self, error: BaseException) -> None:
        super().__init__(error)
        self.error = error


class Link:
    """One thread that owns a port: open, write, read, detect loss, reopen.

    `stop()` sets a flag, wakes the thread with `cancel_read()` and joins; the
    port is only ever closed by the link thread itself.
    """

    def __init__(
        self,
        url: str,
        handler: LinkHandler,
        *,
        baud: int = 9600,
        reconnect: bool = True,
        opener: Callable[[str, int], serial.Serial] = open_port,
        name: str = "fap-link",
        failsafe: bytes = b"",
        on_fault: Callable[[FaultReport], None] | None = None,
    ) -> None:
        """`failsafe`: the bytes written straight to the port after an internal error;
        `on_fault` then gets the report (see `fault.py`)."""
        self.url = url
        self.baud = baud
        self.reconnect = reconnect
        self._handler = handler
        self._opener = opener
        self._lock = threading.Lock()
        self._port: serial.Serial | None = None
        self._wake_pending = False
        self._woken = 0
        """Wakes asked so far."""
        self._served_upto = 0
        """Wakes asked before the thread's latest service began, once what it handed out
        was written: every intent those wakes stood for is on the wire or queued."""
        self._served = threading.Condition(self._lock)
        self._wake_fd = -1
        """The write end of the wake pipe while a port is served by a selector, else -1."""
        self._stop = threading.Event()
        self._failsafe = failsafe
        self._on_fault = on_fault
        self._failure: BaseException | None = None
        self.fault: FaultReport | None = None
        """Set once an internal error ended the link thread's work."""
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)

    # -- any thread ---------------------------------------------------------------
    def start(self) -> None:
        self._thread.start()

    @property
    def running(self) -> bool:
        return self._thread.is_alive()

    def wake(self, hand_over: float = 0.0) -> None:
        """Make the link thread call `service()` now instead of after its read timeout.

        `hand_over`: then wait up to that many seconds for that service to have run and
        what it handed out to be written. Waiting, the caller holds no GIL: the UI
        thread, woken by a key, would go on rendering while the link thread, woken
        too, waited for the GIL (up to the interpreter's 5 ms switch interval)."""
        with self._lock:
            self._woken += 1
            mine = self._woken
            if not self._wake_pending:  # one cancel_read is enough until the thread looked
                self._wake_pending = True
                if self._wake_fd >= 0:
                    with contextlib.suppress(OSError):
                        os.write(self._wake_fd, b"w")
                port = self._port
                if port is not None:
                    # A cancel on a port being lost is harmless: the thread sees the loss.
                    with contextlib.suppress(Exception):
                        port.cancel_read()
            if hand_over > 0 and self.running and threading.current_thread() is not self._thread:
                self._served.wait_for(lambda: self._served_upto >= mine, hand_over)

    def fail(self, error: BaseException) -> None:
        """An internal error found elsewhere (the UI thread): the link thread contains it
        as its own (failsafe straight to the port, crash file, `on_fault`)."""
        if self._failure is None:
            self._failure = error
        self.wake()

    def stop(self, timeout: float = 2.0) -> None:
        """Stop the thread (it closes the port) and wait for it, at most `timeout` s."""
        self._stop.set()
        self.wake()
        if self._thread.is_alive() and threading.current_thread() is not self._thread:
            self._thread.join(timeout)

    # -- the link thread ----------------------------------------------------------
    def _run(self) -> None:
        try:
            self._loop()
        except BaseException as error:  # the guard: whatever else raised ends in the failsafe
            self._contain(error.error if isinstance(error, _Injected) else error)

    def _loop(self) -> None:
        attempt = 0
        while not self._stop.is_set():
            self._check_failure()
            try:
                port = self._opener(self.url, self.baud)
            except PortError as e:
                self._handler.link_down(str(e), LossKind.OPEN_FAILED)
                if not self.reconnect:
                    return
                self._stop.wait(BACKOFF[min(attempt, len(BACKOFF) - 1)])
                attempt += 1
                continue
            attempt = 0
            with self._lock:
                self._port = port
            self._handler.link_up()
            detail, kind = self._serve(port)
            with self._lock:
                self._port = None
                self._wake_pending = False
            with contextlib.suppress(Exception):
                port.close()
            self._handler.link_down(detail, kind)
            if not self.reconnect:
                return
            if kind is not LossKind.CLOSED:
                self._stop.wait(BACKOFF[0])

    def _serve(self, port: serial.Serial) -> tuple[str, LossKind]:
        """Pump bytes until the link is lost or stop is asked; return why it ended.

        Only the port's own calls can be a link loss: an OSError the handler raises
        (the core, the decoder, the capture) is an internal error, and goes up to the
        guard in `_run` like any other.
        """
        fd = _selectable(port)
        if fd is None:
            return self._pump(port, None)
        wake_r, wake_w = os.pipe()
        os.set_blocking(wake_r, False)
        os.set_blocking(wake_w, False)
        waiter = selectors.DefaultSelector()  # epoll here: no FD_SETSIZE limit as select() has
        try:
            try:
                waiter.register(fd, selectors.EVENT_READ, "port")
                waiter.register(wake_r, selectors.EVENT_READ, "wake")
            except (OSError, ValueError):  # a descriptor this selector cannot wait on
                return self._pump(port, None)
            with self._lock:
                self._wake_fd = wake_w
            return self._pump(port, (waiter, wake_r))
        finally:
            with self._lock:
                self._wake_fd = -1
            waiter.close()
            os.close(wake_r)
            os.close(wake_w)

    def _pump(
        self, port: serial.Serial, fds: tuple[selectors.BaseSelector, int] | None
    ) -> tuple[str, LossKind]:
        """`_serve`'s loop: with `fds` (a selector on the port and the wake pipe, and the
        pipe's read end) it waits until a byte, a wake or the handler's next due time,
        then reads as many bytes as the handler wants (at most the port's timeout for the
        rest); without, in the port's read timeout (READ_TIMEOUT)."""
        handler = self._handler
        waiting = functools.partial(_waiting, port)
        while True:
            self._check_failure()  # before stop: a failure found while closing is contained
            if self._stop.is_set():
                break
            with self._lock:
                self._wake_pending = False
                woken = self._woken
            out = handler.service(waiting)
            if out:
                try:
                    port.write(out)
                except LINK_ERRORS as e:
                    return loss_detail(self.url, e), LossKind.LOST
                handler.sent(out)
            with self._lock:
                self._served_upto = woken
                self._served.notify_all()
            try:
                if fds is None:
                    data = port.read(port.in_waiting or 1)
                else:
                    wait, wanted = handler.next_read()
                    if self._readable(port, fds, wait):
                        # The rest of a frame comes within its wire time: wait that
                        # long (for a wake only), then read it; a wake (cancel_read)
                        # or the port's timeout ends the read sooner.
                        have = port.in_waiting
                        if wanted > have:
                            self._rest_on_wire(fds[1], wanted - have)
                        data = port.read(max(port.in_waiting, wanted, 1))
                    else:
                        data = b""
                is_open = port.is_open
            except LINK_ERRORS as e:
                return loss_detail(self.url, e), LossKind.LOST
            if data:
                handler.received(data)
            elif not is_open:
                return f"board disconnected: {self.url} (the port was closed)", LossKind.LOST
        return LossKind.CLOSED.value, LossKind.CLOSED  # the detail a capture's note keeps

    def _readable(
        self, port: serial.Serial, fds: tuple[selectors.BaseSelector, int], wait: float
    ) -> bool:
        """Wait up to `wait` s for the port (True: read it) or a wake (False).

        A port already holding bytes is read at once. A port that says it is readable
        is read even with nothing waiting: that read reports a lost device (pyserial's
        "device reports readiness to read but returned no data"), as before."""
        if port.in_waiting:
            return True
        if self._wake_pending:
            return False  # woken between the service and here: serve again at once
        waiter, wake_r = fds
        ready = {key.data for key, _ in waiter.select(max(0.0, wait))}
        if "wake" in ready:
            with contextlib.suppress(OSError):
                while os.read(wake_r, 64):
                    pass
        return "port" in ready

    def _rest_on_wire(self, wake_r: int, rest: int) -> None:
        """Wait the wire time of all but the last of `rest` more bytes at the baud, or
        until a wake: at 9600 baud a reply's bytes come one a millisecond, and a read of
        all of them woke (select, read) once a byte. The last byte is still waited for
        on the port itself, so its arrival, not this timer, ends the read (a wait for
        all of them came late by the thread's own wake-up: 0.5 ms a round trip in
        stop-and-wait). A 3-byte frame, one byte in, is read as before."""
        if rest >= 3 and self.baud > 0 and not self._wake_pending:
            select.select([wake_r], [], [], (rest - 1) * 10 / self.baud)

    def _check_failure(self) -> None:
        if self._failure is not None:
            raise _Injected(self._failure)

    def _contain(self, error: BaseException) -> None:
        """After an internal error: failsafe to the port, crash file, report; then hold.

        Only the port and bytes fixed at start are used here. The port stays
        open (and silent) until `stop()`, so nothing else can reach the board.
        """
        with self._lock:
            port = self._port
        sent = False
        if port is None or not self._failsafe:
            wire = NOT_OPEN
        else:
            sent, wire = _write_bounded(port, self._failsafe, MINIMAL_WRITE_TIMEOUT)
        report = FaultReport(error, wire, write_crash_file("link thread", error), sent=sent)
        self.fault = report
        if self._on_fault is not None:
            with contextlib.suppress(BaseException):
                self._on_fault(report)
        self._stop.wait()
        with self._lock:
            self._port = None
        if port is not None:
            with contextlib.suppress(BaseException):
                port.close()


def _selectable(port: serial.Serial) -> int | None:
    """The port's file descriptor when a selector can wait on it (pyserial's POSIX
    ports: a device, a pty), else None (URL handlers, Windows)."""
    if not isinstance(port, _SELECTABLE):
        return None
    try:
        fd = port.fileno()
    except LINK_ERRORS:
        return None
    return fd if isinstance(fd, int) and fd >= 0 else None


def _waiting(port: serial.Serial) -> bytes:
    """The bytes already at `port`, read without waiting (`LinkHandler.service`). A lost
    link reads as nothing here: the thread's own read next sees the loss."""
    data = b""
    try:
        # A wake's cancel_read ends the first read at once with nothing (pyserial's POSIX
        # ports look at it first): one more read takes the bytes.
        for _ in range(2):
            n = port.in_waiting
            if not n:
                break
            data += port.read(n)
    except LINK_ERRORS:
        pass
    return data


def _write_bounded(port: serial.Serial, data: bytes, timeout: float) -> tuple[bool, str]:
    """Write `data`, giving up after `timeout` s; whether it was written, and in words.

    The write runs on a thread of its own, which the link thread waits for: no other
    code touches the port meanwhile, and a write that never returns (a socket whose
    peer stopped reading has no write timeout in pyserial) is left behind, not waited
    on. A port with a write timeout of its own gets it too, so the thread ends.
    """
    outcome: list[tuple[bool, str]] = []
    stalled = False, write_failed(TimeoutError(f"it did not finish within {timeout:g} s"))

    def write() -> None:
        try:
            with contextlib.suppress(Exception):
                port.write_timeout = timeout
            port.write(data)
            outcome.append((True, SENT))
        except serial.SerialTimeoutException:
            outcome.append(stalled)
        except BaseException as e:  # reported, never raised
            outcome.append((False, write_failed(e)))

    writer = threading.Thread(target=write, name="fap-failsafe-write", daemon=True)
    writer.start()
    writer.join(timeout + 0.1)  # the port's own timeout first, if it has one
    return outcome[0] if outcome else stalled


_ERRNO = re.compile(r"\[Errno \d+\]\s*")
_FAILED = re.compile(r"^(read|write) failed( \(select\))?:?\s*", re.IGNORECASE)


def loss_detail(url: str, e: BaseException) -> str:
    """One plain line for a link lost under an open port: "board disconnected: URL (why)"."""
    return f"board disconnected: {url} ({_loss_reason(url, e)})"


def _loss_reason(url: str, e: BaseException) -> str:
    code = getattr(e, "errno", None)
    if code is None and e.args and isinstance(e.args[0], int):
        code = e.args[0]  # termios.error(errno, text)
    text = str(e).splitlines()[0] if str(e) else ""
    # pyserial's words for a USB adapter pulled out; the user needs the cause, not them.
    if "returned no data" in text:
        return "the device returned no data: unplugged, or another program opened the port"
    if code == errno.EIO or "Input/output error" in text:
        return "input/output error: unplugged?"
    if "socket disconnected" in text or isinstance(e, ConnectionError):
        return "the connection was closed"
    reason = _FAILED.sub("", _ERRNO.sub("", text))
    for name in (url, url.split("?", 1)[0]):  # the line names the port once already
        reason = reason.replace(name, "")
    reason = reason.strip(" :")
    if reason.lower() in ("", "disconnected"):
        return "the port went away"
    return reason[0].lower() + reason[1:]
