"""`fap-emulator` command-line errors: exit 2 with one line, before serving anything."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import pytest
from emulator_procs import EmulatorProcess

from emulator.cli import parse_address
from emulator.options import OptionError


@pytest.mark.parametrize(
    ("args", "says"),
    [
        ([], "--pty"),
        (["--pty", "P", "--tcp", ":0"], "not allowed"),
        (["--pty", "P", "--mode", "sideways"], "mode"),
        (["--pty", "P", "--baud", "fast"], "argument --baud: expected a whole number"),
        (["--pty", "P", "--rc", "1,2,3"], "argument --rc: expected 4 values, got 3 in '1,2,3'"),
        (["--pty", "P", "--rc", "300,1,2,3"], "argument --rc: values must be whole numbers 0-255"),
        (["--pty", "P", "--turnaround", "x"], "turnaround"),
        (["--pty", "P", "--drop", "some"], "drop"),
        (["--pty", "P", "--corrupt", "-1"], "corrupt"),
        (["--pty", "P", "--garbage", "x"], "garbage"),
        (["--pty", "P", "--split", "-0.1"], "split"),
        (["--pty", "P", "--latency", "soon"], "latency"),
        (["--pty", "P", "--ranges", "0:90"], "argument --ranges: expected 4 LOW:HIGH ranges"),
        (["--tcp", "localhost:99999"], "argument --tcp: expected HOST:PORT"),
        (["--pty", "P", "--colour", "blue"], "--colour"),
    ],
)
def test_bad_options_exit_2_with_one_line(
    start_emulator: Callable[..., EmulatorProcess], tmp_path: Path, args: list[str], says: str
) -> None:
    args = [str(tmp_path / "board") if a == "P" else a for a in args]
    emu = start_emulator(*args, module=True)
    assert emu.wait() == 2
    out, err = emu.proc.stdout.read(), emu.proc.stderr.read().decode()
    assert out == b""
    assert err.count("\n") == 1 and says in err and err.startswith("fap-emulator: error: ")
    assert err.count("got") <= 1
    # argparse already names the option: the message does not name it again.
    assert not re.search(r"argument --(\w+): \1:", err), err
    assert not (tmp_path / "board").exists()


def test_addresses() -> None:
    assert parse_address("127.0.0.1:0") == ("127.0.0.1", 0)
    assert parse_address(":5000") == ("127.0.0.1", 5000)
    assert parse_address("5000") == ("127.0.0.1", 5000)
    assert parse_address("0.0.0.0:1") == ("0.0.0.0", 1)
    assert parse_address("[::1]:7") == ("::1", 7)
    for bad in ("host:", "host:port", "h:70000", ""):
        with pytest.raises(OptionError, match="tcp"):
            parse_address(bad)
