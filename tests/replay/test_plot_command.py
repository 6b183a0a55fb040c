"""`fap-console plot`: the series behind the figure, checked as data from a known capture;
the image at a sensible size; the text plot; every bad input one line and exit 1 or 2."""

from __future__ import annotations

import json
import struct
import sys
from pathlib import Path

import pytest

from fap_console.cli import main
from fap_console.config import ConsoleConfig
from fap_console.replay.series import plot_data
from fap_console.replay.source import CaptureSource
from fap_console.state import Control

T0 = 1_800_000_000.0
KNOWN = [
    # (seconds from T0, record)
    (0.0, {"dir": "rx", "hex": "", "note": "link", "state": "CONNECTED", "detail": "",
           "port": "/dev/ttyUSB0", "baud": 9600}),
    (0.010, {"dir": "tx", "hex": "06000000aa", "origin": ["poll"]}),
    (0.016, {"dir": "rx", "hex": "06102030aa"}),
    (0.020, {"dir": "tx", "hex": "0403aa", "origin": ["poll"]}),
    (0.024, {"dir": "rx", "hex": "0440aa"}),
    (0.5, {"dir": "rx", "hex": "", "note": "arm", "state": "ARMED", "reason": "armed"}),
    (0.510, {"dir": "tx", "hex": "0080aa", "origin": ["failsafe"]}),
    (0.514, {"dir": "rx", "hex": "0080aa"}),
    (1.000, {"dir": "tx", "hex": "00c8aa", "origin": ["write"]}),
    (1.004, {"dir": "rx", "hex": "00c8aa"}),
    (1.500, {"dir": "tx", "hex": "00ffaa", "origin": ["write"]}),
    (1.504, {"dir": "rx", "hex": "fffeaa"}),  # the safety pilot refuses
    (1.600, {"dir": "tx", "hex": "00c8aa", "origin": ["probe"]}),
    (1.604, {"dir": "rx", "hex": "fffeaa"}),
    (2.000, {"dir": "rx", "hex": "", "end": "closed", "records": 13}),
]  # fmt: skip


def write_known(path: Path) -> Path:
    lines = [json.dumps({"t": T0 + dt, **rec}) for dt, rec in KNOWN]
    path.write_text("\n".join(lines) + "\n")
    return path


def approx(values: list[float]) -> object:
    return pytest.approx(values, abs=1e-6)


def test_the_series_are_what_the_capture_says(tmp_path: Path) -> None:
    data = plot_data(CaptureSource.open(write_known(tmp_path / "k.jsonl")), ConsoleConfig())
    assert data.port == "/dev/ttyUSB0" and data.start == T0
    assert data.seconds == pytest.approx(1.604, abs=1e-6)
    rudder = data.servos[0]
    # Commanded: what was sent to command (failsafe, writes), never the probe.
    assert rudder.commanded.t == approx([0.510, 1.000, 1.500])
    assert rudder.commanded.v == [128, 200, 255]
    # Echoed: what the board echoed (the refused 255 was not).
    assert rudder.echoed.t == approx([0.514, 1.004]) and rudder.echoed.v == [128, 200]
    # Read back: the fast read for servos 1-3, the 0x04 read for servo 4.
    assert rudder.readback.t == approx([0.016]) and rudder.readback.v == [0x10]
    assert data.servos[2].readback.v == [0x30]
    assert data.servos[3].readback.t == approx([0.024]) and data.servos[3].readback.v == [0x40]
    assert [(b.control, round(b.start, 3), round(b.end, 3)) for b in data.bands] == [
        (Control.UNKNOWN, 0.0, 0.514),
        (Control.AUTOPILOT, 0.514, 1.504),
        (Control.SAFETY_PILOT, 1.504, 1.604),
    ]
    assert [round(t, 3) for t, _ in data.errors] == [1.504]  # the refused write, not the probe
    assert "refused" in data.errors[0][1]


def png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def test_the_png_renders_at_a_sensible_size(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "plot.png"
    assert main(["plot", str(write_known(tmp_path / "k.jsonl")), "-o", str(out)]) == 0
    width, height = png_size(out)
    assert (width, height) == (1000, 980)  # 10 x 9.8 inches at 100 dpi: four servo rows
    assert f"plot: {out}" in capsys.readouterr().err
    one = tmp_path / "one.png"
    assert main(["plot", str(tmp_path / "k.jsonl"), "--servo", "1", "-o", str(one)]) == 0
    assert png_size(one) == (1000, 320)


def test_an_svg_is_written_too(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "plot.svg"
    assert main(["plot", str(write_known(tmp_path / "k.jsonl")), "-o", str(out)]) == 0
    text = out.read_text()
    assert text.lstrip().startswith("<?xml") and "<svg" in text
    assert "/dev/ttyUSB0" in text  # the title


def test_the_terminal_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write_known(tmp_path / "k.jsonl")
    assert main(["plot", str(path), "--terminal", "--servo", "1"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[0].startswith("/dev/ttyUSB0  ") and "(1.6 s)" in lines[0]
    assert "servo 1 (rudder)" in out and "servo 2" not in out
    ctl = next(line for line in lines if line.startswith("ctl |"))
    assert ctl.strip("ctl |").startswith("?") and "A" in ctl and ctl.rstrip("|").endswith("S")
    err = next(line for line in lines if line.startswith("err |"))
    assert err.count("!") == 1
    top = next(line for line in lines if line.startswith("255 |"))
    assert "+" in top  # the 255 that was sent (and refused)


def test_without_matplotlib_it_says_how_to_install(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import fails as if not installed
    path = write_known(tmp_path / "k.jsonl")
    assert main(["plot", str(path), "-o", str(tmp_path / "x.png")]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install 'fap-console[plot]'" in err
    assert not (tmp_path / "x.png").exists()


@pytest.mark.parametrize(
    ("args", "code", "says"),
    [
        (["missing.jsonl"], 1, "no such capture file"),
        (["junk.txt"], 1, "is not a capture file"),
        (["empty.jsonl"], 1, "holds no records"),
        (["k.jsonl", "-o", "out.pdf"], 2, "give a .png or .svg"),  # usage
        (["k.jsonl", "--servo", "5"], 2, "bad servo '5'"),
    ],
)
def test_bad_input_is_one_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    args: list[str],
    code: int,
    says: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    write_known(tmp_path / "k.jsonl")
    (tmp_path / "junk.txt").write_text("not json\n")
    (tmp_path / "empty.jsonl").write_text("")
    assert main(["plot", *args]) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err
