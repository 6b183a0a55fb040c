"""Serving a board over a pseudo-terminal or a TCP port, with line control on stdin.

One thread: `select` waits on the transport, stdin and the board's next deadline
(the board paces its bytes itself, since baud means nothing on a pty or a socket).
"""

from __future__ import annotations

import contextlib
import errno
import os
import select
import signal
import socket
import struct
import sys
from collections.abc import Callable, Iterator
from typing import TextIO

from .board import Board
from .control import ControlError, Quit, handle
from .linklock import LinkLock

try:  # pseudo-terminals are POSIX; --tcp serves on Windows too
    import fcntl
    import termios
    import tty
except ImportError:  # pragma: no cover - Windows
    HAVE_PTY = False
else:
    HAVE_PTY = True

READ_CHUNK = 4096
_TIOCGEXCL = 0x80045440
"""Linux's "is this tty exclusive?" ioctl (Python's termios lacks it before 3.12)."""


class Stop(Exception):
    """Raised from a signal handler to leave the serving loop."""


def _raise_stop(signum: int, frame: object) -> None:
    raise Stop


@contextlib.contextmanager
def stop_on_signals() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP stop serving (so the finally-blocks clean up)."""
    names = ("SIGINT", "SIGTERM", "SIGHUP")  # Windows has no SIGHUP
    sigs = [getattr(signal, n) for n in names if hasattr(signal, n)]
    old = {s: signal.signal(s, _raise_stop) for s in sigs}
    try:
        yield
    finally:
        for s, handler in old.items():
            signal.signal(s, handler)


class Transport:
    """Where the console's bytes come from and go to."""

    def fds(self) -> list[int]:
        raise NotImplementedError

    def readable(self, fd: int) -> None:
        raise NotImplementedError

    def send(self, data: bytes) -> None:
        raise NotImplementedError

    def client_present(self) -> bool | None:
        """Whether a console is on the other end now; None when that cannot be told."""
        return None

    @property
    def plugged(self) -> bool:
        return True

    def unplug(self) -> None:
        """Pull the cable (the board keeps its state: it has its own power)."""
        raise ControlError("unplug: only a --pty board can be unplugged")

    def replug(self) -> None:
        raise ControlError("replug: only a --pty board can be unplugged")

    def close(self) -> None:
        raise NotImplementedError


class PtyTransport(Transport):
    """A pseudo-terminal: the console opens the slave (via the symlink), we hold the master.

    The emulator keeps its own slave descriptor open, so the console closing and
    re-opening the device never hangs up the master: serving just goes on.
    `LINK.lock` (see linklock) says which live emulator owns the link, so a second
    emulator on the same PATH is refused instead of orphaning the first.

    A board with a boot time must see each open, which a pty does not report;
    every pyserial open flushes its input (tcflush), and in packet mode
    (TIOCPKT) the master reads that flush as a status byte: that is the open.
    """

    def __init__(self, board: Board, link: str) -> None:
        if not HAVE_PTY:  # pragma: no cover - Windows
            raise OSError("pseudo-terminals need Linux or macOS; use --tcp HOST:PORT instead")
        self.board = board
        self.link = link
        # Another live emulator's link is refused before anything is touched; a
        # link left by a dead one (its lock is free) is replaced below.
        self.lock = LinkLock(link)
        try:
            if os.path.lexists(link) and not os.path.islink(link):
                raise OSError(f"{link} exists and is not a symlink; not replacing it")
            self._open()
        except BaseException:
            self.lock.release()
            raise
        self.session = board.attach()

    def _open(self) -> None:
        """A new pair, symlinked at the link path (replacing a stale link)."""
        self.master, self.slave = os.openpty()
        try:
            tty.setraw(self.master)
            tty.setraw(self.slave)  # flushes: before packet mode, so it is no "open"
            self.packets = self.board.boot > 0 and hasattr(termios, "TIOCPKT")
            if self.packets:
                fcntl.ioctl(self.master, termios.TIOCPKT, struct.pack("i", 1))
            os.set_blocking(self.master, False)
            self.device = os.ttyname(self.slave)
            if os.path.islink(self.link):
                os.unlink(self.link)  # a stale link from an earlier run
            os.symlink(self.device, self.link)
        except BaseException:
            os.close(self.master)
            os.close(self.slave)
            raise

    @property
    def plugged(self) -> bool:
        return self.master >= 0

    def unplug(self) -> None:
        """Pull the cable: the pair is closed (the console's open port fails, as a pulled
        USB adapter's does) and the link path goes until `replug`; the board keeps its
        state. The lock stays: the path is still this emulator's."""
        if not self.plugged:
            return
        self.board.detach(self.session)
        self.board.unplug()
        self._drop_link()
        os.close(self.master)
        if self.slave >= 0:
            os.close(self.slave)
        self.master = self.slave = -1

    def replug(self) -> None:
        """Plug it back in: a new pair at the same path, the same board behind it."""
        if self.plugged:
            return
        self._open()
        self.board.replug()
        self.session = self.board.attach()

    def _drop_link(self) -> None:
        # Only our own link goes; one re-pointed elsewhere meanwhile is someone else's.
        with contextlib.suppress(OSError):
            if os.readlink(self.link) == self.device:
                os.unlink(self.link)

    def fds(self) -> list[int]:
        return [self.master] if self.plugged else []

    def readable(self, fd: int) -> None:
        try:
            data = os.read(self.master, READ_CHUNK)
        except BlockingIOError:
            return
        except OSError as e:
            if e.errno == errno.EIO:  # no slave open; cannot happen while we hold one
                return
            raise
        if data and self.packets:
            if data[0] != termios.TIOCPKT_DATA:
                if data[0] & termios.TIOCPKT_FLUSHREAD:
                    self.board.reboot()  # a console opened the port (see the class doc)
                return
            data = data[1:]
        if data:
            self.board.write(self.session, data)

    def send(self, data: bytes) -> None:
        # Nobody reading and the pty buffer full: the bytes are lost, as on a real line.
        if self.plugged:
            with contextlib.suppress(BlockingIOError):
                os.write(self.master, data)

    def client_present(self) -> bool | None:
        """Whether anyone but us has the slave open (Linux; elsewhere None: unknown).

        Our keep-alive descriptor hides a console's close from the master, so let
        go of it for a moment: Linux marks the master hung up exactly when no slave
        descriptor is left, and clears that when one is opened. The pair, its raw
        termios and queued bytes survive while we hold the master.
        """
        if not self.plugged:
            return False
        if not sys.platform.startswith("linux") or self._exclusive() is not False:
            # Under TIOCEXCL our reopen could fail (EBUSY unless root) and lose the
            # keep-alive: rather not know than risk serving.
            return None
        os.close(self.slave)
        self.slave = -1
        try:
            poller = select.poll()
            poller.register(self.master, select.POLLHUP)
            hung_up = any(ev & select.POLLHUP for _, ev in poller.poll(0))
        finally:
            try:
                self.slave = os.open(self.device, os.O_RDWR | os.O_NOCTTY)
            except OSError as e:
                raise OSError(f"lost hold of {self.device}: {e.strerror or e}") from None
        return not hung_up

    def _exclusive(self) -> bool | None:
        """Whether the slave is in exclusive mode (TIOCEXCL, which outlives its setter)."""
        try:
            flag = fcntl.ioctl(self.slave, getattr(termios, "TIOCGEXCL", _TIOCGEXCL), b"\0" * 4)
        except OSError:
            return None
        return struct.unpack("i", flag)[0] != 0

    def close(self) -> None:
        if self.plugged:
            self._drop_link()
            os.close(self.master)
            if self.slave >= 0:
                os.close(self.slave)
        self.lock.release()


class TcpTransport(Transport):
    """Raw bytes over TCP, one client at a time; the next waits in the listen queue.

    A client that waited (it connected while another was served) gets a clean
    start: whatever it sent while it waited is discarded when it is taken up, so
    a command that timed out in the queue is never applied late. A client that
    finds the board free is served from its first byte.
    """

    DISCARD_LIMIT = 1 << 20
    """Most bytes discarded at take-up; more means the client is still sending, so serve it."""

    def __init__(
        self, board: Board, host: str, port: int, say: Callable[[str], None] = lambda line: None
    ) -> None:
        self.board = board
        self.say = say
        """Where connect/disconnect/discard lines go (the server sets it)."""
        family = socket.AF_INET6 if ":" in host else socket.AF_INET
        self.listener = socket.create_server((host, port), family=family, backlog=8)
        self.listener.setblocking(False)
        self.address = self.listener.getsockname()[:2]
        self.client: socket.socket | None = None
        self.client_name = ""
        self.session = 0

    @property
    def url(self) -> str:
        host, port = self.address
        return f"socket://[{host}]:{port}" if ":" in host else f"socket://{host}:{port}"

    def fds(self) -> list[int]:
        return [self.client.fileno() if self.client else self.listener.fileno()]

    def readable(self, fd: int) -> None:
        if self.client is None:
            self._take_next(waited=False)
            return
        try:
            data = self.client.recv(READ_CHUNK)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if data:
            self.board.write(self.session, data)
        else:
            self._drop_client()
            self._take_next(waited=True)

    def _take_next(self, *, waited: bool) -> None:
        """Serve the next client in the listen queue, if any (clients that waited start clean)."""
        while self.client is None:
            try:
                client, peer = self.listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            except OSError as e:
                self.say(f"accept failed: {e.strerror or e}")
                return
            client.setblocking(False)
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self.client = client
            self.client_name = _peer_name(peer)
            self.session = self.board.attach()
            self.say(f"{self.client_name} connected")
            if not waited:
                return
            discarded, closed = _discard_pending(client, self.DISCARD_LIMIT)
            self.say(f"{self.client_name}: discarded {discarded} bytes sent while it waited")
            if closed:  # it gave up while it waited: on to the next one in the queue
                self._drop_client()

    def _drop_client(self) -> None:
        if self.client is not None:
            self.client.close()
            self.client = None
            self.board.detach(self.session)
            self.say(f"{self.client_name} disconnected")

    def send(self, data: bytes) -> None:
        if self.client is None:
            return
        try:
            self.client.send(data)
        except BlockingIOError:
            pass  # the client is not reading: lost, as on a real line
        except OSError:
            self._drop_client()
            self._take_next(waited=True)

    def client_present(self) -> bool:
        return self.client is not None

    def close(self) -> None:
        self._drop_client()
        self.listener.close()


def _peer_name(peer: tuple) -> str:
    host, port = peer[:2]
    return f"client [{host}]:{port}" if ":" in host else f"client {host}:{port}"


def _discard_pending(sock: socket.socket, limit: int) -> tuple[int, bool]:
    """Read and drop what `sock` holds right now, without blocking: (bytes, peer closed)."""
    discarded = 0
    while discarded < limit:
        try:
            chunk = sock.recv(min(READ_CHUNK, limit - discarded))
        except (BlockingIOError, InterruptedError):
            return discarded, False
        except OSError:
            return discarded, True
        if not chunk:
            return discarded, True
        discarded += len(chunk)
    return discarded, False


class Server:
    """Runs one board on one transport until `quit` or a signal."""

    def __init__(
        self,
        board: Board,
        transport: Transport,
        *,
        control_fd: int | None = 0,
        out: TextIO = sys.stdout,
        err: TextIO = sys.stderr,
    ) -> None:
        self.board = board
        self.transport = transport
        self.control_fd = control_fd
        self.out = out
        self.err = err
        self._pending = b""
        self._replug_at: float | None = None
        """When an `unplug SECONDS` ends (board clock)."""
        if isinstance(transport, TcpTransport):
            # Connection events are diagnostics: stderr keeps stdout one reply per control line.
            transport.say = lambda line: self.say(line, self.err)

    def say(self, line: str, stream: TextIO | None = None) -> None:
        stream = stream or self.out
        with contextlib.suppress(OSError, ValueError):
            print(line, file=stream, flush=True)

    def run(self) -> None:
        """Serve until `quit` (returns) or a signal (raises Stop)."""
        board, transport = self.board, self.transport
        while True:
            fds = transport.fds()
            if self.control_fd is not None:
                fds.append(self.control_fd)
            deadlines = [t for t in (board.next_deadline(), self._replug_at) if t is not None]
            now = board.clock()
            timeout = max(0.0, min(deadlines) - now) if deadlines else None
            ready, _, _ = select.select(fds, [], [], timeout)
            if self._replug_at is not None and board.clock() >= self._replug_at:
                self._replug_at = None
                transport.replug()
                self.say("replugged", self.err)  # stdout: one reply per control line
            for fd in ready:
                if fd == self.control_fd:
                    if self._control() is Quit:
                        return
                else:
                    transport.readable(fd)
            self._pump()

    def _pump(self) -> None:
        t = self.transport
        session = getattr(t, "session", 0)
        if (isinstance(t, TcpTransport) and t.client is None) or not t.plugged:
            return
        data = self.board.read(session, 1 << 16, 0)
        if data:
            t.send(data)

    def _unplug(self, seconds: float | None) -> str:
        """`unplug SECONDS` (None: `replug`, at once)."""
        if seconds is None:
            self._replug_at = None
            self.transport.replug()
            return "replugged"
        self.transport.unplug()
        self._replug_at = self.board.clock() + seconds
        return f"unplugged for {seconds:g} s"

    def _control(self) -> object:
        assert self.control_fd is not None
        try:
            chunk = os.read(self.control_fd, READ_CHUNK)
        except OSError:
            chunk = b""
        if not chunk:
            # EOF on stdin (CI, a closed pipe) does not stop serving; only quit or a signal.
            self.control_fd = None
            lines = [self._pending] if self._pending else []
            self._pending = b""
        else:
            *lines, self._pending = (self._pending + chunk).split(b"\n")
        for raw in lines:
            line = raw.decode("utf-8", errors="replace").strip()
            try:
                reply = handle(
                    self.board,
                    line,
                    client_present=self.transport.client_present,
                    unplug=self._unplug,
                )
            except Quit:
                self.say("quit")
                return Quit
            except ControlError as e:
                self.say(f"error: {e}", self.err)
                continue
            if reply is not None:
                self.say(reply)
        return None
