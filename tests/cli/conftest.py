"""Helpers for CLI tests: run `main(argv)` in-process and split what it printed."""

from __future__ import annotations

from dataclasses import dataclass

import pytest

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
def cli(capsys: pytest.CaptureFixture[str]):  # noqa: ANN201 - a callable fixture
    """`cli("send", "--port", URL, "1", "2")` -> Run(code, out, err)."""

    def run(*argv: str) -> Run:
        capsys.readouterr()
        code = main(list(argv))
        out, err = capsys.readouterr()
        return Run(code, out, err)

    return run
