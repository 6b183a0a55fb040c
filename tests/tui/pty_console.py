"""A console in a subprocess on a pseudo-terminal of its own (as over SSH), and a board to watch.

`Terminal` is the console's terminal: keys in, everything drawn kept; it can stop
reading (a stalled SSH client: the console's writes fill the pty and block) and
hang up (a dropped link). `PtyBoard` is `fap-emulator --pty` in another process,
asked for what it holds with its `status` control line.
"""

from __future__ import annotations

import fcntl
import os
import select
import signal
import struct
import subprocess
import sys
import termios
import threading
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from waiting import wait_for

from fap_console.capture.records import read_capture
from fap_console.protocol import ReplyDecoder, RequestDecoder

DEADLINE = 20.0
"""Seconds for a subprocess console to start, draw or stop; the machine is shared."""


class Terminal(threading.Thread):
    """The console's terminal: keys in, everything it draws kept (with when it came)."""

    def __init__(self, rows: int = 24, cols: int = 80) -> None:
        super().__init__(name="terminal", daemon=True)
        self.master, self.slave = os.openpty()
        self.resize(rows, cols)
        self._screen = bytearray()
        self._chunks: list[tuple[float, int]] = []
        self._last = time.monotonic()
        self._lock = threading.Lock()
        self._halt = threading.Event()
        self._reading = threading.Event()
        self._reading.set()

    def resize(self, rows: int, cols: int) -> None:
        fcntl.ioctl(self.master, termios.TIOCSWINSZ, struct.pack("HHHH", rows, cols, 0, 0))

    def run(self) -> None:
        while not self._halt.is_set():
            if not self._reading.wait(0.05):
                continue
            if not select.select([self.master], [], [], 0.05)[0]:
                continue
            try:
                data = os.read(self.master, 65536)
            except OSError:  # EIO: the console closed its end
                return
            if not data:
                return
            with self._lock:
                self._last = time.monotonic()
                self._chunks.append((self._last, len(data)))
                self._screen += data

    def bytes_between(self, start: float, end: float) -> int:
        """Bytes drawn between two `time.monotonic()` readings."""
        with self._lock:
            return sum(n for t, n in self._chunks if start <= t < end)

    def chunks(self, since: int = 0) -> list[tuple[float, bytes]]:
        """What was drawn from byte `since` on, as it came: (`time.monotonic()` when read,
        the bytes of that read), the first cut to start at `since`."""
        out, start = [], 0
        with self._lock:
            for t, n in self._chunks:
                end = start + n
                if end > since:
                    out.append((t, bytes(self._screen[max(start, since) : end])))
                start = end
        return out

    def seen(self, text: bytes, since: int = 0) -> bool:
        with self._lock:
            return text in self._screen[since:]

    def press(self, key: bytes) -> float:
        """Type `key`; returns the wall time it was typed."""
        wall = time.time()
        os.write(self.master, key)
        return wall

    def output(self, since: int = 0) -> bytes:
        with self._lock:
            return bytes(self._screen[since:])

    def mark(self) -> int:
        with self._lock:
            return len(self._screen)

    def quiet_for(self) -> float:
        """Seconds since the console last wrote anything (since the start if it never did)."""
        with self._lock:
            return time.monotonic() - self._last

    def stop_reading(self) -> None:
        """Read nothing more (the terminal still open): what the console writes piles up."""
        self._reading.clear()

    def start_reading(self) -> None:
        """Read again (the stalled SSH client came back)."""
        self._reading.set()

    def unread(self) -> int:
        """Bytes the console wrote that nobody has read."""
        buf = fcntl.ioctl(self.master, termios.FIONREAD, b"\0\0\0\0")
        return int(struct.unpack("i", buf)[0])

    def hang_up(self) -> None:
        """Close the terminal (once), as a dropped SSH link does."""
        if self.master >= 0:
            self._halt.set()
            self._reading.set()
            self.join(5)
            os.close(self.master)
            self.master = -1


def wait(condition: Callable[[], object], what: str, timeout: float = DEADLINE) -> None:
    wait_for(condition, what, timeout)


def block_output(proc: subprocess.Popen[bytes], term: Terminal) -> None:
    """Stop reading the terminal and make the console repaint until its writes block.

    Each resize is a full repaint; once the pty's buffer is full the bytes unread
    stop growing: the console's writer is stuck in write(), its queue fills, and
    the event loop blocks behind it.
    """
    term.stop_reading()
    seen, still = -1, 0
    deadline = time.monotonic() + DEADLINE
    size = 0
    while still < 10:
        assert time.monotonic() < deadline, f"output never blocked ({term.unread()} B unread)"
        size += 1
        term.resize(24 + size % 2, 80 + size % 7)
        proc.send_signal(signal.SIGWINCH)  # no controlling terminal: no kernel SIGWINCH
        time.sleep(0.05)  # a resize per 50 ms: the unread bytes are what is polled
        unread = term.unread()
        still = still + 1 if unread == seen and unread > 0 else 0
        seen = unread


def frames(capture: Path, direction: str, before: float | None = None) -> list[object]:
    """The frames the console sent ("tx") or the board answered ("rx"), from its capture;
    `before`: only those recorded before that wall time."""
    decoder = RequestDecoder() if direction == "tx" else ReplyDecoder()
    out: list[object] = []
    if not capture.exists():
        return out
    for record in read_capture(capture):
        if record.dir == direction and (before is None or record.t < before):
            out.extend(decoder.feed(record.data))
    return out


def process_state(proc: subprocess.Popen[bytes]) -> str:
    """The process's state letter from /proc ("T": stopped by a signal, "S": sleeping)."""
    status = Path(f"/proc/{proc.pid}/status").read_text()
    return next(x for x in status.splitlines() if x.startswith("State:")).split()[1]


def start_console(
    term: Terminal, argv: Sequence[str], state: Path, unset: Sequence[str] = (), **env: str
) -> subprocess.Popen[bytes]:
    """`python argv...` with the terminal as stdin, stdout and stderr, in a session of its
    own (the terminal is not its controlling one: no kernel SIGHUP on hang-up); `env` added
    to this process's environment, the variables named in `unset` taken out."""
    environ = {**os.environ, "TERM": "xterm-256color", "XDG_STATE_HOME": str(state), **env}
    for name in unset:
        environ.pop(name, None)
    proc = subprocess.Popen(
        [sys.executable, *argv],
        stdin=term.slave,
        stdout=term.slave,
        stderr=term.slave,
        env=environ,
        start_new_session=True,
    )
    os.close(term.slave)
    return proc


def console_on_a_terminal(
    state: Path, port: str, capture: Path, *options: str
) -> tuple[Terminal, subprocess.Popen[bytes]]:
    """`fap-console --port PORT --record CAPTURE OPTIONS` on a fresh 80x24 terminal."""
    term = Terminal()
    term.start()
    argv = ["-m", "fap_console.cli", "--port", port, "--record", str(capture), *options]
    return term, start_console(term, argv, state)


def quit_with_q(term: Terminal, proc: subprocess.Popen[bytes]) -> int:
    """`q`; the console exits 0 and prints its closing lines. Where those lines start."""
    mark = term.mark()
    os.write(term.master, b"q")
    assert proc.wait(DEADLINE) == 0
    wait(lambda: b"capture: " in term.output(mark), "the lines after the screen")
    return mark


def arm(term: Terminal) -> None:
    """Arm through the question, once the console shows CONNECTED."""
    wait(lambda: b"CONNECTED" in term.output(), "CONNECTED on the screen")
    os.write(term.master, b"a")
    wait(lambda: b"Press y to arm" in term.output(), "the arm question")
    os.write(term.master, b"y")


def unlock_throttle(term: Terminal) -> None:
    """Armed: the throttle's own yes (`u`, then `y`), before its keys move it."""
    mark = term.mark()
    os.write(term.master, b"u")
    wait(lambda: b"Press y to unlock" in term.output(mark), "the unlock question")
    os.write(term.master, b"y")
    wait(lambda: b"unlocked until STOP" in term.output(mark), "the throttle unlocked")


def stop(proc: subprocess.Popen[bytes], term: Terminal) -> None:
    if proc.poll() is None:
        proc.kill()
        proc.wait()
    term.hang_up()


class PtyBoard:
    """`fap-emulator --pty PATH --baud 0`: the board in a process of its own."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "emulator", "--pty", str(path), "--baud", "0"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
        )
        wait(path.exists, "fap-emulator's pseudo-terminal")

    def status(self, field: str) -> str:
        """One `field=value` of the board's `status` line: the value."""
        assert self.proc.stdin is not None and self.proc.stdout is not None
        self.proc.stdin.write(b"status\n")
        self.proc.stdin.flush()
        while True:
            line = self.proc.stdout.readline().decode()
            assert line, "fap-emulator ended"
            for word in line.split():
                if word.startswith(f"{field}="):
                    return word.split("=", 1)[1]

    def commanded(self) -> tuple[int, ...]:
        """The values the board holds (what the servos are driven to in AUTO)."""
        return tuple(int(v) for v in self.status("commanded").split(","))

    def requests(self) -> int:
        return int(self.status("requests"))

    def close(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for pipe in (self.proc.stdin, self.proc.stdout):
            if pipe is not None:
                pipe.close()
