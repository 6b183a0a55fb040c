"""Helpers for CLI tests: run `main(argv)` in-process and split what it printed."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from processes import stop_all
from waiting import wait_for

from fap_console.cli import main


@dataclass
class Run:
    code: int
    out: str
    err: str

    @property
    def err_lines(self) -> list[str]:
        """stderr without the `capture: PATH` note every board command prints."""
        return [
            line
            for line in self.err.splitlines()
            if not line.startswith(("capture: ", "JUnit report: "))
        ]

    def error_line(self) -> str:
        """The one error line of a failed run (asserting exactly one, and no traceback)."""
        assert "Traceback" not in self.err
        lines = self.err_lines
        assert len(lines) == 1, self.err
        assert lines[0].startswith("fap-console")
        return lines[0]


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., Run]:
    """`cli("send", "--port", URL, "1", "2")` -> Run(code, out, err)."""

    def run(*argv: str) -> Run:
        capsys.readouterr()
        code = main(list(argv))
        out, err = capsys.readouterr()
        return Run(code, out, err)

    return run


@pytest.fixture
def pty_board(pty_board_with: Callable[..., str]) -> str:
    """`fap-emulator --pty PATH` at 9600 baud in a subprocess: a real serial device."""
    return pty_board_with("--rc", "10,20,30,40")


@pytest.fixture
def pty_board_with(tmp_path: Path) -> Iterator[Callable[..., str]]:
    """`pty_board_with(*options)`: a `fap-emulator --pty` with those options; its path."""
    import os
    import subprocess
    import sys

    procs: list[subprocess.Popen[bytes]] = []

    def start(*options: str) -> str:
        link = tmp_path / f"board{len(procs)}"
        proc = subprocess.Popen(
            [sys.executable, "-m", "emulator", "--pty", str(link), *options],
            stdin=subprocess.PIPE,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
        )
        procs.append(proc)

        def made() -> bool:
            if proc.poll() is not None:
                pytest.fail(f"fap-emulator exited: {proc.stderr.read().decode()}")  # type: ignore[union-attr]
            return os.path.exists(link)

        wait_for(made, "fap-emulator's pseudo-terminal", 20)
        return str(link)

    try:
        yield start
    finally:
        stop_all(procs)
