"""`fap-console decode`: frames, board errors, garbage, gaps and bad lines, in text and JSON."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fap_console.capture import CaptureWriter
from fap_console.cli import main

T0 = 1_700_000_000.0


def capture(path: Path, records: list[tuple[float, str, str]]) -> Path:
    writer = CaptureWriter(path)
    for t, direction, hexdata in records:
        writer.write(T0 + t, direction, bytes.fromhex(hexdata))  # type: ignore[arg-type]
    writer.close()
    path.touch()  # the writer creates the file with its first record; keep empty captures
    return path


SESSION = [
    (0.000, "tx", "0080aa"),  # set servo 1 to 128
    (0.004, "rx", "00"),  # its echo, split over two reads
    (0.006, "rx", "80aa"),
    (0.010, "tx", "0401aa"),  # read servo 2
    (0.016, "rx", "0433aa"),
    (0.020, "tx", "040055"),  # a read with a bad checksum byte
    (0.027, "rx", "fffdaa"),  # checksum error
    (2.500, "tx", "0100aa"),  # after a 2.47 s silence
    (2.506, "rx", "12fffeaa"),  # garbage, then safety pilot error
]


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


def test_decode_shows_frames_errors_garbage_and_gaps(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = capture(tmp_path / "c.jsonl", SESSION)
    code, out, err = run(["decode", str(path)], capsys)
    assert (code, err) == (0, "")
    lines = out.splitlines()
    assert lines[0].startswith("capture starts ")
    body = "\n".join(lines)
    assert "tx  00 80 aa" in body and "set servo 1 (rudder) to 128 (50.1°)" in body
    assert "rx  00 80 aa" in body and "echo servo 1 (rudder) 128 (50.1°)" in body
    assert "read reply servo 2 (elevator) = 51 (32.0°)" in body
    assert "tx  04 00 55" in body and "skipped 3 bytes" in body
    assert "board error: checksum (0xFD)" in body
    assert "--- 2.473 s of silence ---" in body
    assert "rx  12" in body and "skipped 1 byte " in body
    assert "board error: safety pilot (0xFE)" in body
    assert "(+6.0 ms)" in body  # the echo, 6 ms after its request
    assert lines[-1].startswith("summary: 2.506 s, 3 frames tx, 4 rx; board errors: ")
    assert "gaps over 1 s: 1" in lines[-1]


def test_decode_json_is_one_object_per_line_accounting_for_every_byte(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = capture(tmp_path / "c.jsonl", SESSION)
    code, out, _ = run(["decode", "--json", str(path)], capsys)
    assert code == 0
    records = [json.loads(line) for line in out.splitlines()]
    kinds = [r["kind"] for r in records]
    assert kinds.count("gap") == 1
    assert kinds[-1] == "summary"
    errors = [r for r in records if r["kind"] == "error"]
    assert [(r["code"], r["error"]) for r in errors] == [
        (0xFD, "checksum (0xFD)"),
        (0xFE, "safety pilot (0xFE)"),
    ]
    assert errors[0]["t"] == pytest.approx(T0 + 0.027)
    for direction in ("tx", "rx"):
        shown = "".join(r["hex"] for r in records if r.get("dir") == direction)
        assert shown == "".join(h for _, d, h in SESSION if d == direction)
    assert records[-1]["errors"] == {"checksum (0xFD)": 1, "safety pilot (0xFE)": 1}
    assert records[-1]["gaps"] == 0 + 1


def test_a_smaller_gap_threshold_finds_more_silences(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = capture(tmp_path / "c.jsonl", SESSION)
    code, out, _ = run(["decode", "--json", "--gap", "0.005", str(path)], capsys)
    assert code == 0
    assert json.loads(out.splitlines()[-1])["gaps"] == 4  # 0.006, 0.007, 2.473 and 0.006 s


def test_bad_lines_are_reported_with_their_numbers_and_fail_the_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = capture(tmp_path / "c.jsonl", SESSION[:3])
    with path.open("a") as f:
        f.write('{"t": 1, "dir": "up", "hex": "00"}\n')
        f.write("[1, 2]\n")
        f.write('{"t": 1700000001, "dir": "rx", "hex": "zz"}\n')
        f.write('{"t": 1700000001, "dir": "tx", "hex": "00')  # cut off by kill -9
    code, out, err = run(["decode", str(path)], capsys)
    assert code == 1
    assert err == f"fap-console: {path}: 4 bad capture lines (listed above)\n"
    assert f'bad capture line {path}:4: "dir" must be' in out
    assert f"{path}:5: not a JSON object" in out
    assert f'{path}:6: "hex" is not hex digits' in out
    assert f"{path}:7: not a JSON object" in out and "cut off" in out
    assert "echo servo 1 (rudder) 128" in out  # the good lines are still decoded


def test_frames_are_shown_as_the_bytes_that_crossed_the_wire(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A fast read's three middle bytes are don't-care: shown as sent, not as zeros.
    path = capture(tmp_path / "c.jsonl", [(0.0, "tx", "065aa53caa"), (0.006, "rx", "06010203aa")])
    code, out, _ = run(["decode", "--json", str(path)], capsys)
    assert code == 0
    frames = [json.loads(line) for line in out.splitlines()][:2]
    assert [(r["dir"], r["hex"], r["frame"]) for r in frames] == [
        ("tx", "065aa53caa", "FastRead"),
        ("rx", "06010203aa", "FastReadReply"),
    ]


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda p: p / "absent.jsonl", "no such capture file"),
        (lambda p: p, "is a directory"),
    ],
)
def test_an_unreadable_capture_is_one_line_exit_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], make, message: str
) -> None:
    code, out, err = run(["decode", str(make(tmp_path))], capsys)
    assert code == 1
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


# Random bytes, and fast reads with random don't-care bytes (whole frames a decoder
# could show re-encoded instead of as sent).
data = st.one_of(
    st.binary(max_size=12),
    st.binary(min_size=3, max_size=3).map(lambda b: b"\x06" + b + b"\xaa"),
)
chunks = st.lists(
    st.tuples(st.floats(0, 3, allow_nan=False), st.sampled_from(["tx", "rx"]), data),
    max_size=30,
)


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=60)
@given(chunks)
def test_any_capture_decodes_and_every_byte_is_shown_once(
    tmp_path_factory: pytest.TempPathFactory,
    capsys: pytest.CaptureFixture[str],
    records: list[tuple[float, str, bytes]],
) -> None:
    t = 0.0
    timed = []
    for dt, direction, data in records:
        t += dt
        timed.append((t, direction, data.hex()))
    path = capture(tmp_path_factory.mktemp("cap") / "c.jsonl", timed)
    capsys.readouterr()
    code, out, err = run(["decode", "--json", str(path)], capsys)
    assert (code, err) == (0, "")
    shown = [json.loads(line) for line in out.splitlines()]
    for direction in ("tx", "rx"):
        got = "".join(r["hex"] for r in shown if r.get("dir") == direction)
        assert got == "".join(h for _, d, h in timed if d == direction)
