"""Usage errors: one line on stderr naming the problem, exit 2, never a traceback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from fap_console.cli import main

URL = "fapemu://?baud=0"

USAGE = [
    (["send", "--port", URL, "5", "10"], "servo must be 1-4, got 5"),
    (["send", "--port", URL, "0", "10"], "servo must be 1-4, got 0"),
    (["send", "--port", URL, "1", "256"], "value must be 0-255, got 256"),
    (["send", "--port", URL, "1", "-1"], "value must be 0-255, got -1"),
    (["send", "--port", URL, "one", "10"], "servo must be an integer, got 'one'"),
    (["send", "--port", URL, "1"], "required: VALUE"),
    (["fast-write", "--port", URL, "1", "2"], "required: V3"),
    (["fast-write", "--port", URL, "1", "2", "x"], "value must be an integer, got 'x'"),
    (["sweep", "--port", URL], "required: --servo"),
    (["sweep", "--port", URL, "--servo", "1", "--step", "0"], "step must be 1-255, got 0"),
    (["sweep", "--port", URL, "--servo", "1", "--repeat", "0"], "repeat must be >= 1, got 0"),
    (["sweep", "--port", URL, "--servo", "1", "--window", "9"], "window must be 1-8, got 9"),
    (["read", "--port", ""], "must be a device path or URL"),
    (["read", "--port", URL, "--baud", "fast"], "baud must be an integer"),
    (["read", "--port", URL, "--record", "x", "--no-record"], "not allowed with argument"),
    (["decode", "f", "--gap", "-1"], "must be a positive number of seconds"),
    (["decode"], "required: FILE"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
    (["read"], "no port given: use --port URL"),
]


@pytest.mark.parametrize(("argv", "words"), USAGE, ids=[" ".join(a) for a, _ in USAGE])
def test_usage_errors_are_one_line_exit_2(
    argv: list[str], words: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1, err
    assert words in err
    assert err.startswith("fap-console")


def test_the_real_entry_point_reports_usage_in_one_line() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "fap_console.cli", "send", "--port", URL, "9", "1"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2
    assert proc.stdout == ""
    assert proc.stderr == (
        "fap-console send: argument SERVO: servo must be 1-4, got 9 "
        "(see 'fap-console send --help')\n"
    )


def test_help_exits_0_and_lists_every_subcommand(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for name in ("ports", "send", "fast-write", "read", "sweep", "check", "decode"):
        assert name in out


def test_headless_commands_never_import_textual() -> None:
    code = (
        "import sys; from fap_console.cli import main; main(['ports', '--json']); "
        "sys.stderr.write(str(any(m.split('.')[0] == 'textual' for m in sys.modules)))"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0
    assert proc.stderr == "False"
