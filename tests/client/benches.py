"""Client test helpers: emulated boards in process (fapemu://) and on a pseudo-terminal.

A `Bench` is a board the test can poke at while the client talks to it: the
in-process board through `emulator.get_board`, the pty board through the
control lines on its stdin (`fap-emulator --pty PATH` in a subprocess).
"""

from __future__ import annotations

import queue
import subprocess
import sys
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import Future
from pathlib import Path

from waiting import wait_for

import emulator
from fap_console.config import ConsoleConfig
from fap_console.protocol import Reply
from fap_console.state import LinkState, Snapshot

emulator.register()

QUIET = ConsoleConfig(poll_hz=0, boot_wait=0)
"""No polling and no boot wait (a board already up; the wait has its own tests): only
the frames a test asks for cross the wire."""


def connected(s: Snapshot) -> bool:
    return s.link is LinkState.CONNECTED


def wait_until(cond: Callable[[], bool], timeout: float, what: str) -> None:
    """Poll a condition outside the client (a subprocess, a board) with a deadline."""
    wait_for(cond, what, timeout)


def results_or_errors(
    futures: Iterable[Future[Reply]], errors: type[Exception] | tuple[type[Exception], ...]
) -> list[Reply | Exception]:
    """Each future's reply, or the error of `errors` it failed with, in order."""
    out: list[Reply | Exception] = []
    for f in futures:
        try:
            out.append(f.result(10))
        except errors as e:
            out.append(e)
    return out


class Bench:
    """A board under test: its URL and the switches a test flips."""

    url: str

    def requests(self) -> list[bytes]:
        """The request frames the board decoded, oldest first (its `requests` control)."""
        reply = self.control("requests")
        assert reply == "requests" or reply.startswith("requests "), reply
        listed = reply.removeprefix("requests").strip()  # none: the reply's space is stripped
        return [bytes.fromhex(h) for h in listed.split(",")] if listed else []

    def set_mode(self, mode: str) -> None:
        raise NotImplementedError

    def set_rc(self, values: tuple[int, int, int, int]) -> None:
        raise NotImplementedError

    def commanded(self) -> tuple[int, ...]:
        raise NotImplementedError

    def fault(self, name: str, value: str) -> None:
        raise NotImplementedError


class FapemuBench(Bench):
    def __init__(self, name: str, options: str = "") -> None:
        self.name = name
        self.url = f"fapemu://{name}" + (f"?{options}" if options else "")
        self.board = emulator.get_board(name)

    def set_mode(self, mode: str) -> None:
        self.board.set_mode(mode)

    def set_rc(self, values: tuple[int, int, int, int]) -> None:
        self.board.set_rc(values)

    def commanded(self) -> tuple[int, ...]:
        return self.board.commanded

    def fault(self, name: str, value: str) -> None:
        self.board.set_fault(name, value)


class PtyEmulator(Bench):
    """`fap-emulator --pty PATH` in a subprocess, controlled through its stdin."""

    def __init__(self, path: Path, *args: str) -> None:
        self.path = path
        self.url = str(path)
        self.args = args
        self.proc: subprocess.Popen[str] | None = None
        self._lines: queue.Queue[str] = queue.Queue()

    def start(self) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "emulator", "--pty", str(self.path), *self.args],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        self._lines = queue.Queue()
        threading.Thread(target=self._pump, args=(self.proc, self._lines), daemon=True).start()
        device = self._line(10.0)
        assert device.startswith("/dev/"), f"emulator did not announce a device: {device!r}"

    @staticmethod
    def _pump(proc: subprocess.Popen[str], lines: queue.Queue[str]) -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.put(line.strip())

    def _line(self, timeout: float = 5.0) -> str:
        try:
            return self._lines.get(timeout=timeout)
        except queue.Empty:
            raise AssertionError("the pty emulator said nothing") from None

    def control(self, line: str) -> str:
        assert self.proc is not None and self.proc.stdin is not None
        self.proc.stdin.write(line + "\n")
        self.proc.stdin.flush()
        return self._line()

    def status(self) -> dict[str, str]:
        reply = self.control("status")
        assert reply.startswith("status "), reply
        return dict(w.split("=", 1) for w in reply.split()[1:])

    def set_mode(self, mode: str) -> None:
        assert self.control(f"mode {mode}") == f"mode {mode}"

    def set_rc(self, values: tuple[int, int, int, int]) -> None:
        self.control("rc " + ",".join(map(str, values)))

    def commanded(self) -> tuple[int, ...]:
        return tuple(int(v) for v in self.status()["commanded"].split(","))

    def fault(self, name: str, value: str) -> None:
        self.control(f"fault {name} {value}")

    def kill(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait(10)

    def stop(self) -> None:
        if self.proc is not None and self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(10)
        for stream in (self.proc.stdin, self.proc.stdout, self.proc.stderr) if self.proc else ():
            if stream is not None:
                stream.close()
