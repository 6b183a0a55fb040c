"""Helpers for tests that run the console as a subprocess."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
from waiting import PROCESS_DEADLINE, wait_for

CONSOLE = [sys.executable, "-m", "fap_console.cli"]
"""The console's real entry point, as `python -m` runs it."""


def console(*argv: str, env: dict[str, str] | None = None) -> subprocess.Popen[str]:
    """`fap-console ARGV` in a subprocess, stdout and stderr piped as text.

    Python's fault handler is on, so that `dump_and_kill` can show where a hung one was.
    """
    return subprocess.Popen(
        [*CONSOLE, *argv],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONFAULTHANDLER": "1", **(env or {})},
    )


def run_console(*argv: str) -> subprocess.CompletedProcess[str]:
    """`fap-console ARGV` run to its end: exit code, stdout and stderr as text."""
    return subprocess.run([*CONSOLE, *argv], capture_output=True, text=True, timeout=60)


def reap(proc: subprocess.Popen[Any]) -> None:
    """Kill `proc` if a failed step left it running, and collect it."""
    if proc.poll() is None:
        proc.kill()
        proc.communicate()


def dump_and_kill(proc: subprocess.Popen[str], what: str) -> None:
    """Fail saying `what` did not happen, with every thread's stack of the hung `proc`."""
    proc.send_signal(signal.SIGABRT)  # the fault handler prints each thread's stack
    out, err = proc.communicate()
    pytest.fail(f"{what}; its threads:\n{err}\nits output:\n{out}")


def stop_all(procs: list[subprocess.Popen[bytes]]) -> None:
    """Terminate each helper process (kill one that ignores it for 10 s); close its pipes."""
    for proc in procs:
        proc.terminate()
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        for stream in (proc.stdin, proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()


def wait_for_lines(path: Path, count: int, proc: subprocess.Popen[str], timeout: float) -> None:
    """Until `path` (written by `proc`) has `count` lines; fails if `proc` exits first."""

    def written() -> bool:
        if proc.poll() is not None:
            pytest.fail(f"console exited early: {proc.communicate()}")
        return path.exists() and path.read_text().count("\n") >= count

    try:
        wait_for(written, f"{path} to have {count} lines", timeout)
    except AssertionError:
        proc.kill()
        raise


def signal_after_lines(
    proc: subprocess.Popen[str], capture: Path, count: int, sig: signal.Signals
) -> tuple[str, str]:
    """Once `proc` recorded `count` lines to `capture`, `sig` to it; its stdout and stderr."""
    try:
        wait_for_lines(capture, count, proc, timeout=PROCESS_DEADLINE)
        proc.send_signal(sig)
        try:
            return proc.communicate(timeout=PROCESS_DEADLINE)
        except subprocess.TimeoutExpired:
            dump_and_kill(proc, f"the console did not end {PROCESS_DEADLINE} s after {sig.name}")
            raise
    finally:
        reap(proc)


def answer_on_a_terminal(argv: list[str], answer: bytes) -> tuple[int, bytes, bytes]:
    """`fap-console ARGV` with stdin on a pseudo-terminal, `answer` typed; code, stdout, stderr."""
    master, slave = os.openpty()
    proc = subprocess.Popen(
        [*CONSOLE, *argv], stdin=slave, stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    os.close(slave)
    try:
        os.write(master, answer)
        out, err = proc.communicate(timeout=30)
    finally:
        reap(proc)
        os.close(master)
    return proc.returncode, out, err
