"""A scripted person for `fap-console preflight`: reads its prompts, answers on its stdin, and
moves the emulator's switch and sticks (`fap-emulator --pty`'s stdin) on cue from the text."""

from __future__ import annotations

import contextlib
import os
import re
import select
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

BIN = Path(sys.executable).parent

CUES = (
    ("manual", re.compile(r"switch to MANUAL", re.I)),
    ("auto", re.compile(r"switch to AUTO", re.I)),
    ("stick", re.compile(r"move stick (\d)", re.I)),
    ("repeat", re.compile(r"Repeat this step\? \[y/n\] $", re.M)),
    ("yn", re.compile(r"\[y/n\] $", re.M)),
    ("enter", re.compile(r"press Enter $", re.M)),
)


class Emulator:
    """`fap-emulator --pty PATH OPTIONS`, driven line by line on its stdin."""

    def __init__(self, path: Path, *options: str) -> None:
        self.proc = subprocess.Popen(
            [str(BIN / "fap-emulator"), "--pty", str(path), *options],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
        )
        self.path = path
        self.line()  # the device it serves

    def line(self, timeout: float = 10) -> str:
        assert self.proc.stdout is not None
        ready, _, _ = select.select([self.proc.stdout], [], [], timeout)
        assert ready, "no line from the emulator"
        return self.proc.stdout.readline().decode().strip()

    def control(self, line: str) -> str:
        assert self.proc.stdin is not None
        self.proc.stdin.write(line.encode() + b"\n")
        self.proc.stdin.flush()
        return self.line()

    def status(self) -> dict[str, str]:
        text = self.control("status")
        return dict(part.split("=", 1) for part in text.split()[1:] if "=" in part)

    def stop(self) -> None:
        with contextlib.suppress(OSError):
            self.proc.kill()
        self.proc.wait(10)


@dataclass
class Outcome:
    code: int
    out: str
    err: str
    cues: list[str] = field(default_factory=list)

    @property
    def report_dir(self) -> Path:
        last = self.out.strip().splitlines()[-1]
        assert last.startswith("report: "), self.out
        return Path(last.removeprefix("report: ")).parent


def run_preflight(
    emulator: Emulator,
    report: Path,
    *args: str,
    on_cue: Callable[[str, re.Match[str], subprocess.Popen[bytes]], bool] | None = None,
    timeout: float = 120,
) -> Outcome:
    """Run the check with the person answering every prompt; `on_cue` may take one over
    (return True: handled). The person gets the check's own time to act (a test that
    waits for a timeout passes a short `--timeout` in `args`): a timeout only ends a wait
    nobody answers, and on a loaded machine the scripted person reacts late."""
    proc = subprocess.Popen(
        [str(BIN / "fap-console"), "preflight", "--port", str(emulator.path), "--report",
         str(report), "--hold", "0.02", *args],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
    )  # fmt: skip
    assert proc.stdin and proc.stdout and proc.stderr
    err, out, seen = "", b"", 0
    cues: list[str] = []
    deadline = time.monotonic() + timeout
    open_fds = {proc.stdout.fileno(), proc.stderr.fileno()}
    while open_fds:
        assert time.monotonic() < deadline, f"preflight did not end: {err[-2000:]}"
        ready, _, _ = select.select(list(open_fds), [], [], 1.0)
        for fd in ready:
            chunk = os.read(fd, 65536)
            if not chunk:
                open_fds.discard(fd)
            elif fd == proc.stdout.fileno():
                out += chunk
            else:
                err += chunk.decode()
        while True:
            found = [(m.start(), name, m) for name, rx in CUES if (m := rx.search(err, seen))]
            if not found:
                break
            _, name, match = min(found, key=lambda f: f[0])
            seen = match.end()
            cues.append(name)
            if on_cue is not None and on_cue(name, match, proc):
                continue
            if name == "manual":
                emulator.control("mode manual")
            elif name == "auto":
                emulator.control("mode auto")
            elif name == "stick":
                emulator.control(f"stick {match.group(1)} sweep")
            elif name in ("repeat", "yn", "enter"):
                answer = {"repeat": "n", "yn": "y", "enter": ""}[name]
                with contextlib.suppress(BrokenPipeError):
                    proc.stdin.write(answer.encode() + b"\n")
                    proc.stdin.flush()
    code = proc.wait(30)
    return Outcome(code, out.decode(), err, cues)


def interrupt(proc: subprocess.Popen[bytes]) -> None:
    proc.send_signal(signal.SIGINT)
