"""Usage errors: one line on stderr naming the problem, exit 2, never a traceback."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from processes import run_console

from fap_console.cli import main
from fap_console.commands.args import servo_number, servo_value

URL = "fapemu://?baud=0"

USAGE = [
    (["send", "--port", URL, "5", "10"], "servo must be 1-4, got 5"),
    (["send", "--port", URL, "0", "10"], "servo must be 1-4, got 0"),
    (["send", "--port", URL, "1", "256"], "value must be 0-255, got 256"),
    (["send", "--port", URL, "1", "-1"], "value must be 0-255, got -1"),
    (["send", "--port", URL, "one", "10"], "servo must be a decimal number 1-4, got 'one'"),
    (["send", "--port", URL, "0x1", "10"], "servo must be a decimal number 1-4, got '0x1'"),
    (
        ["send", "--port", URL, "1", "0b11"],
        "value must be 0-255 (decimal) or 0x00-0xFF (hex), got '0b11'",
    ),
    (
        ["send", "--port", URL, "1", "1_0"],
        "value must be 0-255 (decimal) or 0x00-0xFF (hex), got '1_0'",
    ),
    (["send", "--port", URL, "1", "0x100"], "value must be 0-255, got 0x100"),
    (
        ["sweep", "--port", URL, "--servo", "1", "--step", "0x40"],
        "step must be a decimal number 1-255, got '0x40'",
    ),
    (["sweep", "--port", URL, "--servo", "\u0661"], "servo must be a decimal number 1-4"),
    (["send", "--port", URL, "1"], "required: VALUE"),
    (["fast-write", "--port", URL, "1", "2"], "required: V3"),
    (
        ["fast-write", "--port", URL, "1", "2", "x"],
        "value must be 0-255 (decimal) or 0x00-0xFF (hex), got 'x'",
    ),
    (["sweep", "--port", URL], "required: --servo"),
    (["sweep", "--port", URL, "--servo", "1", "--step", "0"], "step must be 1-255, got 0"),
    (["sweep", "--port", URL, "--servo", "1", "--repeat", "0"], "repeat must be >= 1, got 0"),
    (["sweep", "--port", URL, "--servo", "1", "--window", "11"], "window must be auto or 1-10"),
    (["read", "--port", ""], "must be a device path or URL"),
    (["read", "--port", URL, "--baud", "fast"], "baud must be a decimal number"),
    (["read", "--port", URL, "--record", "x", "--no-record"], "not allowed with argument"),
    (["decode", "f", "--gap", "-1"], "must be a positive number of seconds"),
    (["decode"], "required: FILE"),
    (["frobnicate"], "invalid choice: 'frobnicate'"),
    (["read"], "no port given: use --port URL"),
    (
        ["--no-record", "send", "--port", URL, "--record", "sub.jsonl", "1", "2"],
        "--record and --no-record conflict: give one",
    ),
    (
        ["--record", "top.jsonl", "read", "--port", URL, "--no-record"],
        "--record and --no-record conflict: give one",
    ),
    (
        ["--port", URL, "read", "--port", "fapemu://other"],
        f"--port given twice: {URL} before the subcommand, fapemu://other after it; give one",
    ),
    (["--json"], "--json needs a subcommand"),
    (["--deadman", "-5"], "--deadman: must be 0 (off) or up to 86400 seconds, got -5"),
    (["--deadman", "soon"], "--deadman: must be a number of seconds (0 turns it off), got 'soon'"),
    (["--deadman", "nan"], "--deadman: must be 0 (off) or up to 86400 seconds, got nan"),
    (
        ["--deadman", "5", "send", "--port", URL, "1", "2"],
        "--deadman is for the terminal console; send does not take it",
    ),
]


@pytest.mark.parametrize(("argv", "words"), USAGE, ids=[" ".join(a) for a, _ in USAGE])
def test_usage_errors_are_one_line_exit_2(
    argv: list[str], words: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    out, err = capsys.readouterr()
    if "--json" in argv:  # asked for JSON: the failure comes as an object too
        assert json.loads(out)["ok"] is False
    else:
        assert out == ""
    assert err.count("\n") == 1, err
    assert words in err
    assert err.startswith("fap-console")


def test_a_conflict_across_levels_writes_no_capture(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    capture = tmp_path / "sub.jsonl"
    argv = ["--no-record", "send", "--port", URL, "--record", str(capture), "1", "2"]
    assert main(argv) == 2
    assert not capture.exists()


@pytest.mark.parametrize(
    "argv",
    [
        ["--json", "--port", URL, "--no-record", "read"],
        ["--port", URL, "read", "--json", "--no-record"],
        ["--port", URL, "--no-record", "read", "--port", URL, "--json"],
    ],
)
def test_common_options_work_before_or_after_the_subcommand(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 0
    out, err = capsys.readouterr()
    assert err == ""
    assert json.loads(out)["values"] == [0, 0, 0, 0]


def test_the_real_entry_point_reports_usage_in_one_line() -> None:
    proc = run_console("send", "--port", URL, "9", "1")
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


@given(st.integers(-1000, 1000), st.sampled_from(["{}", "0x{:x}", "0X{:02X}", "{:03d}"]))
def test_a_value_is_accepted_exactly_when_it_is_0_to_255(number: int, form: str) -> None:
    text = form.format(number) if number >= 0 else str(number)
    if 0 <= number <= 255:
        assert servo_value(text) == number
    else:
        with pytest.raises(argparse.ArgumentTypeError, match="value must be 0-255"):
            servo_value(text)


@given(st.integers(0, 255), st.sampled_from(["0b{:b}", "0o{:o}", "{}_0", "+{}", "0x_{:x}"]))
def test_other_number_forms_are_refused_for_values(number: int, form: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match=r"\(decimal\) or 0x00-0xFF"):
        servo_value(form.format(number))


@given(st.integers(1, 4), st.sampled_from(["{}", "0{}", "00{}"]))
def test_a_servo_is_decimal_with_or_without_leading_zeros(number: int, form: str) -> None:
    assert servo_number(form.format(number)) == number


@given(st.integers(1, 4), st.sampled_from(["0x{:x}", "0b{:b}", "0o{:o}"]))
def test_a_servo_is_never_hex_or_binary(number: int, form: str) -> None:
    with pytest.raises(argparse.ArgumentTypeError, match="servo must be a decimal number"):
        servo_number(form.format(number))


@given(st.text(max_size=12))
def test_any_text_is_a_servo_number_or_a_one_line_reason(text: str) -> None:
    try:
        servo = servo_number(text)
    except argparse.ArgumentTypeError as e:
        assert "\n" not in str(e) and str(e).startswith("servo must be")
    else:
        assert 1 <= servo <= 4
