"""The real console's screen as a person reads it (pyte), and `fap-emulator --pty` to poke at.

`Screen` feeds everything a `pty_console.Terminal` received to a VT emulator and
answers with text lines, so a test reads the mode bar's words as they are on the
glass, not as some widget holds them. `Board` is the emulator in a process of its
own at 9600 baud, driven by its control lines (mode, faults, unplug).
"""

from __future__ import annotations

import queue
import re
import subprocess
import sys
import threading
import time
from collections.abc import Callable
from pathlib import Path

import pyte
from pty_console import DEADLINE, Terminal


def _blanks(text: str) -> str:
    return re.sub(r"\s+", " ", text)


class Screen:
    """What `term` shows now (80x24 unless told)."""

    def __init__(self, term: Terminal, columns: int = 80, lines: int = 24) -> None:
        self.term = term
        self.screen = pyte.Screen(columns, lines)
        self._stream = pyte.ByteStream(self.screen)
        self._fed = 0

    def display(self) -> list[str]:
        """Every row as it is now, trailing blanks kept (what arrived fed first)."""
        data = self.term.output(self._fed)
        self._fed += len(data)
        self._stream.feed(data)
        return list(self.screen.display)

    def lines(self) -> list[str]:
        return [line.rstrip() for line in self.display()]

    def text(self) -> str:
        """The whole screen, its rows joined by newlines."""
        return "\n".join(self.display())

    def has(self, text: str) -> bool:
        """`text` is within one row of the screen now."""
        return any(text in line for line in self.display())

    def shows(self, *texts: str) -> bool:
        """Every one of `texts` is somewhere on the screen now (a log line wrapped onto
        the next screen line counts: runs of blanks and line ends are one space)."""
        shown = _blanks(" " + " ".join(self.lines()) + " ")
        return all(_blanks(t) in shown for t in texts)

    def line(self, n: int) -> str:
        return self.lines()[n]

    def wait_for(self, *texts: str, timeout: float = DEADLINE) -> float:
        """Wait until the screen shows all of `texts`; when it did (time.monotonic())."""
        deadline = time.monotonic() + timeout
        while not self.shows(*texts):
            if time.monotonic() > deadline:
                shown = "\n".join(self.lines())
                raise AssertionError(f"the screen never showed {texts!r}; it shows:\n{shown}")
            time.sleep(0.02)
        return time.monotonic()


class Board:
    """`fap-emulator --pty PATH` at 9600 baud with the sticks held away from the failsafe."""

    def __init__(self, path: Path, *options: str) -> None:
        self.path = path
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "emulator", "--pty", str(path), *options],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            text=True,
        )
        self._lines: queue.Queue[str] = queue.Queue()
        threading.Thread(target=self._pump, daemon=True).start()
        assert self._line(DEADLINE).startswith("/dev/"), "no pseudo-terminal announced"

    def _pump(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self._lines.put(line.strip())

    def _line(self, timeout: float = 10.0) -> str:
        try:
            return self._lines.get(timeout=timeout)
        except queue.Empty:
            raise AssertionError("fap-emulator said nothing") from None

    def control(self, line: str) -> str:
        assert self.proc.stdin is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return self._line()

    def status(self) -> dict[str, str]:
        reply = self.control("status")
        return dict(w.split("=", 1) for w in reply.split()[1:] if "=" in w)

    def commanded(self) -> tuple[int, ...]:
        """What the board holds (drives in AUTO)."""
        return tuple(int(v) for v in self.status()["commanded"].split(","))

    def outputs(self) -> tuple[int, ...]:
        """What the servos are driven to now."""
        return tuple(int(v) for v in self.status()["outputs"].split(","))

    def requests(self) -> int:
        return int(self.status()["requests"])

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        for pipe in (self.proc.stdin, self.proc.stdout):
            if pipe is not None:
                pipe.close()


def until(condition: Callable[[], object], what: str, timeout: float = DEADLINE) -> float:
    """Wait for `condition`; when it held (time.monotonic())."""
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.02)
    return time.monotonic()
