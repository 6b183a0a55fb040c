"""SIGTERM and SIGHUP end the real console like `q`: failsafe on the wire, terminal restored.

The console runs in a subprocess on a pseudo-terminal of its own (as over SSH), on
an unpaced emulated board, recording a capture file: what it sent and what the
board echoed are read back from that file.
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
from collections.abc import Callable
from pathlib import Path

import pytest

from fap_console.capture import read_capture
from fap_console.config import ConsoleConfig
from fap_console.protocol import ReplyDecoder, RequestDecoder, ServoEcho, SetServo

DEADLINE = 20.0
"""Seconds for a subprocess console to start, draw or stop; the machine is shared."""

CONSOLE = """
import sys
from fap_console.tui.app import create_app
app = create_app("fapemu://signalled?baud=0", record=sys.argv[1])
app.run()
sys.exit(app.return_code)
"""


class Terminal(threading.Thread):
    """The console's terminal: keys in, everything it draws kept."""

    def __init__(self) -> None:
        super().__init__(name="terminal", daemon=True)
        self.master, self.slave = os.openpty()
        fcntl.ioctl(self.slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 80, 0, 0))
        self._screen = bytearray()
        self._lock = threading.Lock()
        self._halt = threading.Event()

    def run(self) -> None:
        while not self._halt.is_set():
            if not select.select([self.master], [], [], 0.05)[0]:
                continue
            try:
                data = os.read(self.master, 65536)
            except OSError:  # EIO: the console closed its end
                return
            if not data:
                return
            with self._lock:
                self._screen += data

    def output(self, since: int = 0) -> bytes:
        with self._lock:
            return bytes(self._screen[since:])

    def hang_up(self) -> None:
        """Close the terminal (once), as a dropped SSH link does."""
        if self.master >= 0:
            self._halt.set()
            self.join(5)
            os.close(self.master)
            self.master = -1

    def mark(self) -> int:
        with self._lock:
            return len(self._screen)


def wait(condition: Callable[[], object], what: str) -> None:
    deadline = time.monotonic() + DEADLINE
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.01)


def frames(capture: Path, direction: str) -> list[object]:
    decoder = RequestDecoder() if direction == "tx" else ReplyDecoder()
    out: list[object] = []
    if not capture.exists():
        return out
    for record in read_capture(capture):
        if record.dir == direction:
            out.extend(decoder.feed(record.data))
    return out


@pytest.mark.parametrize(
    ("number", "hang_up"),
    [(signal.SIGTERM, False), (signal.SIGHUP, False), (signal.SIGHUP, True)],
    ids=["SIGTERM", "SIGHUP", "SIGHUP-terminal-gone"],
)
def test_a_signal_while_armed_sends_failsafe_and_restores_the_terminal(
    tmp_path: Path, number: signal.Signals, hang_up: bool
) -> None:
    """`hang_up`: the terminal closes first, as when an SSH link drops."""
    capture = tmp_path / "capture.jsonl"
    term = Terminal()
    term.start()
    env = {**os.environ, "TERM": "xterm-256color", "XDG_STATE_HOME": str(tmp_path)}
    proc = subprocess.Popen(
        [sys.executable, "-c", CONSOLE, str(capture)],
        stdin=term.slave,
        stdout=term.slave,
        stderr=term.slave,
        env=env,
        start_new_session=True,
    )
    os.close(term.slave)
    failsafe = ConsoleConfig().failsafe
    try:
        wait(lambda: b"CONNECTED" in term.output(), "CONNECTED on the screen")
        os.write(term.master, b"a")
        wait(lambda: b"Press y to arm" in term.output(), "the arm question")
        os.write(term.master, b"y")
        wait(lambda: ServoEcho(4, failsafe[3]) in frames(capture, "rx"), "the arming failsafe")
        # Plain keys, not an arrow: an escape sequence split by a slow machine is a
        # lone escape and two letters.
        os.write(term.master, b"3c")  # the throttle, from its failsafe 0 to the centre
        moved = ServoEcho(3, 128)
        wait(lambda: moved in frames(capture, "rx"), "the throttle moved")
        sent_before = len(frames(capture, "tx"))
        mark = term.mark()
        if hang_up:
            term.hang_up()
        proc.send_signal(number)
        assert proc.wait(DEADLINE) == 128 + number
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        term.hang_up()

    after = frames(capture, "tx")[sent_before:]
    expected = [SetServo(n, v) for n, v in enumerate(failsafe, start=1)]
    assert [f for f in after if isinstance(f, SetServo)] == expected
    assert frames(capture, "rx")[-4:] == [ServoEcho(n, v) for n, v in enumerate(failsafe, 1)]
    if hang_up:
        return
    restored = term.output(mark)
    assert b"\x1b[?1049l" in restored, "still in the alternate screen"
    assert b"\x1b[?1000l" in restored, "mouse reporting left on"
    assert b"\x1b[?25h" in restored, "cursor left hidden"
