"""End to end: the console as a subprocess on a real pseudo-terminal, its output read by
a VT emulator (pyte), over a busy run: arm, moves, the safety pilot's switch both ways,
the traffic pane, STOP, polling off. At the end the terminal must equal a forced full
repaint (a resize by a column and back), cell for cell (issue 8)."""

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

import pyte

DEADLINE = 20.0
"""Seconds any one wait may take; the machine is shared."""
QUIET = 1.5
"""Seconds without output that count as a still screen (the status line repaints its
round trip and wire share at most once a second)."""
WIDTH, HEIGHT = 80, 24

CONSOLE = """
from fap_console.tui.app import create_app
# Sparklines sampled never: a sample each second would move the screen during the check.
app = create_app(None, record=False, spark_hz=0)
app.run()
"""


class Pty(threading.Thread):
    """The console's terminal: keys in, every byte it writes kept in order."""

    def __init__(self) -> None:
        super().__init__(name="pty", daemon=True)
        self.master, self.slave = os.openpty()
        self.set_size(WIDTH, HEIGHT)
        self._out = bytearray()
        self._last = time.monotonic()
        self._lock = threading.Lock()

    def set_size(self, width: int, height: int) -> None:
        fcntl.ioctl(self.master, termios.TIOCSWINSZ, struct.pack("HHHH", height, width, 0, 0))

    def run(self) -> None:
        while True:
            if not select.select([self.master], [], [], 0.05)[0]:
                continue
            try:
                data = os.read(self.master, 65536)
            except OSError:
                return
            if not data:
                return
            with self._lock:
                self._out += data
                self._last = time.monotonic()

    def output(self, since: int = 0) -> bytes:
        with self._lock:
            return bytes(self._out[since:])

    def mark(self) -> int:
        with self._lock:
            return len(self._out)

    def quiet_for(self) -> float:
        with self._lock:
            return time.monotonic() - self._last

    def type(self, keys: bytes) -> None:
        os.write(self.master, keys)


def wait(condition: Callable[[], object], what: str, timeout: float = DEADLINE) -> None:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)


def emulate(data: bytes, width: int = WIDTH, height: int = HEIGHT) -> pyte.Screen:
    screen = pyte.Screen(width, height)
    pyte.ByteStream(screen).feed(data)
    return screen


def grid(screen: pyte.Screen) -> list[list[object]]:
    return [[screen.buffer[y][x] for x in range(screen.columns)] for y in range(screen.lines)]


def test_the_terminal_equals_a_full_repaint_after_a_busy_run(tmp_path: Path) -> None:
    term = Pty()
    term.start()
    env = {
        **os.environ,
        "TERM": "xterm-256color",
        "COLORTERM": "truecolor",
        "XDG_STATE_HOME": str(tmp_path),
    }
    env.pop("NO_COLOR", None)
    proc = subprocess.Popen(
        [sys.executable, "-c", CONSOLE],
        stdin=term.slave,
        stdout=term.slave,
        stderr=term.slave,
        env=env,
        start_new_session=True,
    )
    os.close(term.slave)

    live = pyte.Screen(WIDTH, HEIGHT)
    stream = pyte.ByteStream(live)
    fed = 0

    def screen_text() -> str:
        nonlocal fed
        data = term.output(fed)
        fed += len(data)
        stream.feed(data)
        return "\n".join(live.display)

    def shows(text: str) -> Callable[[], bool]:
        return lambda: text in screen_text()

    try:
        wait(shows(" CONNECTED "), "CONNECTED")
        term.type(b"a")
        wait(shows("Press y to arm"), "the arm question")
        term.type(b"y")
        wait(shows("Servos: ARMED"), "ARMED")

        def enter(servo: int, value: int) -> None:
            """Select `servo` and type an exact value into its dialog."""
            term.type(str(servo).encode())
            time.sleep(0.05)  # the selection is its own repaint, as a typist's is
            term.type(b"=")
            wait(shows(": exact value"), "the value entry")
            term.type(f"{value}\r".encode())
            wait(lambda: ": exact value" not in screen_text(), "the value entry closed")

        # Plain keys (an arrow's escape sequence can arrive split on a slow machine).
        enter(1, 40)
        enter(3, 200)
        term.type(b"t")  # the traffic pane: the log narrows, its lines wrap again
        enter(2, 7)
        term.type(b"f")  # fast write: servos 1-3 in one frame
        enter(1, 250)
        term.type(b"f")
        term.type(b"m")  # the safety pilot takes over: shown once a servo command answers
        enter(4, 99)
        wait(shows("SAFETY PILOT"), "SAFETY PILOT")
        enter(2, 128)
        time.sleep(1.0)  # the safety pilot's sticks move the read-backs meanwhile
        term.type(b"m")
        enter(1, 128)
        wait(lambda: "SAFETY PILOT" not in screen_text().split("\n")[0], "AUTOPILOT again")
        term.type(b"t")
        term.type(b" ")
        wait(shows("DISARMED"), "STOP")
        term.type(b"p")
        wait(shows("poll off"), "polling off")
        wait(lambda: term.quiet_for() > QUIET, "a still screen", timeout=30.0)

        before = grid(emulate(term.output()))
        # Forced full repaint: a column narrower, and back.
        for width in (WIDTH - 1, WIDTH):
            mark = term.mark()
            term.set_size(width, HEIGHT)
            proc.send_signal(signal.SIGWINCH)
            wait(lambda m=mark: term.output(m), f"a repaint at {width} columns")
            wait(lambda: term.quiet_for() > 0.3, "the repaint written")
        after = emulate(term.output(mark))
        assert proc.poll() is None, "the console died"
        term.type(b"q")
        assert proc.wait(DEADLINE) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(term.master)

    repainted = grid(after)
    diff = [
        f"row {y:2}: terminal {''.join(c.data for c in a)!r}\n"
        f"        repainted {''.join(c.data for c in b)!r}"
        for y, (a, b) in enumerate(zip(before, repainted, strict=True))
        if a != b
    ]
    assert not diff, "the terminal showed what a full repaint does not:\n" + "\n".join(diff)
