"""A `fap-emulator` subprocess for tests: stdout/stderr lines with deadlines, always killable."""

from __future__ import annotations

import contextlib
import os
import select
import subprocess
import sys
import time
from pathlib import Path
from typing import IO

from waiting import PROCESS_DEADLINE


class EmulatorProcess:
    """`fap-emulator` (or `python -m emulator`) in a subprocess, with line-wise stdout/stderr."""

    def __init__(self, argv: list[str]) -> None:
        self.proc = subprocess.Popen(
            argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE
        )
        self._bufs = {self.proc.stdout.fileno(): b"", self.proc.stderr.fileno(): b""}

    def _line(self, stream: IO[bytes], timeout: float) -> str:
        fd = stream.fileno()
        deadline = time.monotonic() + timeout
        while b"\n" not in self._bufs[fd]:
            left = deadline - time.monotonic()
            if left <= 0:
                raise AssertionError(f"no line from the emulator within {timeout} s")
            ready, _, _ = select.select([fd], [], [], left)
            if ready:
                chunk = os.read(fd, 4096)
                if not chunk:
                    raise AssertionError(f"emulator closed its output: {self._bufs[fd]!r}")
                self._bufs[fd] += chunk
        line, self._bufs[fd] = self._bufs[fd].split(b"\n", 1)
        return line.decode()

    # A new Python process's first line and its exit wait on a loaded machine's scheduler
    # (seen: an emulator took over 10 s to exit after SIGTERM at load 8 on 2 cores).
    def line(self, timeout: float = PROCESS_DEADLINE) -> str:
        """The next stdout line."""
        return self._line(self.proc.stdout, timeout)

    def err_line(self, timeout: float = PROCESS_DEADLINE) -> str:
        """The next stderr line."""
        return self._line(self.proc.stderr, timeout)

    def send(self, line: str) -> None:
        self.proc.stdin.write(line.encode() + b"\n")
        self.proc.stdin.flush()

    def control(self, line: str) -> str:
        """Send a control line and return its confirmation."""
        self.send(line)
        return self.line()

    def wait(self, timeout: float = PROCESS_DEADLINE) -> int:
        return self.proc.wait(timeout)

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait(PROCESS_DEADLINE)
        for f in (self.proc.stdin, self.proc.stdout, self.proc.stderr):
            with contextlib.suppress(OSError):
                f.close()


def emulator_command() -> list[str]:
    """`fap-emulator` as a user runs it: the console script next to this Python."""
    script = Path(sys.executable).with_name("fap-emulator")
    return [str(script)] if script.exists() else [sys.executable, "-m", "emulator"]
