"""A `fap-emulator --pty` subprocess for the benchmarks: a real serial device at 9600 baud."""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def pty_board(*options: str) -> Iterator[str]:
    """Yield the path of a fresh emulated board's pseudo-terminal; stop the emulator after."""
    with tempfile.TemporaryDirectory(prefix="fap-bench-") as tmp:
        link = Path(tmp) / "board"
        proc = subprocess.Popen(
            [sys.executable, "-m", "emulator", "--pty", str(link), *options],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        try:
            deadline = time.monotonic() + 20
            while not os.path.exists(link):
                if proc.poll() is not None:
                    raise RuntimeError(f"fap-emulator exited: {proc.stderr.read().decode()}")  # type: ignore[union-attr]
                if time.monotonic() > deadline:
                    raise RuntimeError("fap-emulator never made its pseudo-terminal")
                time.sleep(0.01)  # another process's symlink: nothing to wait on but time
            yield str(link)
        finally:
            proc.terminate()
            try:
                proc.wait(10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            for stream in (proc.stdin, proc.stderr):
                if stream is not None:
                    stream.close()
