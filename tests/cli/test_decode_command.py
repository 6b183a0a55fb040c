"""`fap-console decode`: frames, board errors, garbage, gaps and bad lines, in text and JSON."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from emulator import forget_board, get_board
from fap_console.capture.records import CaptureWriter
from fap_console.cli import main

T0 = 1_700_000_000.0


def capture(path: Path, records: list[tuple[float, str, str]], closed: bool = True) -> Path:
    """A capture of `records`, closed as the console closes one (its closing record last)."""
    writer = CaptureWriter(path)
    for t, direction, hexdata in records:
        writer.write(T0 + t, direction, bytes.fromhex(hexdata))  # type: ignore[arg-type]
    if closed:
        writer.close(T0 + max((t for t, _, _ in records), default=0.0))
    else:
        writer._close_locked()  # as a killed run leaves it: no closing record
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
    path = capture(tmp_path / "c.jsonl", SESSION[:3], closed=False)
    with path.open("a") as f:
        f.write('{"t": 1, "dir": "up", "hex": "00"}\n')
        f.write("[1, 2]\n")
        f.write('{"t": 1700000001, "dir": "rx", "hex": "zz"}\n')
        f.write('{"t": 1700000001, "dir": "tx", "hex": "00')  # cut off by kill -9
    code, out, err = run(["decode", str(path)], capsys)
    assert code == 1
    assert err == f"fap-console: {path}: 3 bad capture lines (listed above)\n"
    assert f'bad capture line {path}:4: "dir" must be' in out
    assert f"{path}:5: not a JSON object" in out
    assert f'{path}:6: "hex" is not hex digits' in out
    assert "--- line 7, the last, is cut off" in out  # a note, not a bad line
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


def test_a_binary_file_is_not_a_capture_file_said_once(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "firmware.bin"
    path.write_bytes(bytes(range(255, -1, -1)) * 40)  # 41 "lines" of bytes, none a record
    code, out, err = run(["decode", str(path)], capsys)
    assert (code, out) == (1, "")
    assert err == f"fap-console: {path}: not a capture file (line 1: not UTF-8 text)\n"


def test_a_text_file_is_not_a_capture_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "console.toml"
    path.write_text("\n# a config\nport = 'fapemu://'\nbaud = 9600\n")
    code, out, err = run(["decode", str(path)], capsys)
    assert (code, out) == (1, "")
    assert err.startswith(f"fap-console: {path}: not a capture file (line 2: not a JSON object")
    assert err.count("\n") == 1


def test_a_capture_cut_off_by_kill_9_decodes_fully_with_a_note(
    cli, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "killed.jsonl"
    made = cli("sweep", "--port", "fapemu://?baud=0", "--record", str(path), "--servo", "1",
               "--step", "64")  # fmt: skip
    assert made.code == 0
    whole = path.read_bytes()
    path.write_bytes(whole[:-12])  # the last line half written, as kill -9 leaves it
    lines = whole.count(b"\n")
    complete = tmp_path / "complete.jsonl"  # what the run had written in full
    complete.write_bytes(whole[: whole.rstrip(b"\n").rfind(b"\n") + 1])
    code, out, err = run(["decode", "--json", str(path)], capsys)
    assert (code, err) == (0, "")
    records = [json.loads(line) for line in out.splitlines()]
    assert [r["line"] for r in records if r["kind"] == "cut_off"] == [lines]
    summary = records[-1]
    assert summary["ok"] is True and summary["bad_lines"] == 0
    assert summary["cut_off_line"] == lines
    code, out, _ = run(["decode", "--json", str(complete)], capsys)
    expected = json.loads(out.splitlines()[-1])
    assert summary["frames"] == expected["frames"] and summary["no_reply"] == expected["no_reply"]
    assert summary["frames"]["tx"] > 10


def test_requests_without_a_reply_are_marked_and_replies_timed_to_their_own_request(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = capture(
        tmp_path / "c.jsonl",
        [
            (0.000, "tx", "0401aa"),  # read servo 2: never answered
            (0.300, "tx", "0402aa"),  # read servo 3, after a timeout
            (0.307, "rx", "0421aa"),  # its reply
            (0.400, "tx", "000aaa"),  # two writes in flight (window 2)
            (0.403, "tx", "0014aa"),
            (0.410, "rx", "0014aa"),  # only the second is echoed: the first got none
        ],
    )
    code, out, _ = run(["decode", "--json", str(path)], capsys)
    assert code == 0
    records = [json.loads(line) for line in out.splitlines()]
    assert [(r["line"], r["request"]) for r in records if r["kind"] == "no_reply"] == [
        (1, "0401aa"),
        (4, "000aaa"),
    ]
    replies = [r for r in records if r.get("dir") == "rx"]
    assert [(r["answers_line"], r["rtt_ms"]) for r in replies] == [(2, 7.0), (5, 7.0)]
    assert "read reply servo 3 (throttle) = 33" in replies[0]["text"]
    assert records[-1]["no_reply"] == 2
    text = run(["decode", str(path)], capsys)[1]
    assert "no reply to read servo 2 (elevator) (line 1)" in text
    assert text.count("no reply to ") == 2


def test_a_real_capture_with_lost_replies_marks_each_one(cli, tmp_path: Path) -> None:
    name = f"decode-drop-{tmp_path.name}"
    board = get_board(name)
    try:
        path = tmp_path / "drop.jsonl"
        cli("sweep", "--port", f"fapemu://{name}?baud=0&drop=5", "--record", str(path),
            "--servo", "1", "--step", "32")  # fmt: skip
        decoded = cli("decode", "--json", str(path))
        assert decoded.code == 0
        summary = json.loads(decoded.out.splitlines()[-1])
        assert summary["no_reply"] == board.status()["counters"]["dropped"] == 5
        assert summary["unmatched_replies"] == 0
    finally:
        forget_board(name)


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


def test_a_capture_without_its_closing_record_ended_early_and_claims_no_missing_reply(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    records = [
        (0.000, "tx", "0080aa"),  # answered
        (0.006, "rx", "0080aa"),
        (0.010, "tx", "0401aa"),  # the last request: what came back was never recorded
    ]
    path = capture(tmp_path / "early.jsonl", records, closed=False)
    code, out, err = run(["decode", "--json", str(path)], capsys)
    assert (code, err) == (0, "")
    shown = [json.loads(line) for line in out.splitlines()]
    assert [r["kind"] for r in shown][-3:] == ["not_recorded", "ended_early", "summary"]
    assert shown[-3]["line"] == 3 and shown[-3]["request"] == "0401aa"
    summary = shown[-1]
    assert (summary["closed"], summary["no_reply"], summary["not_recorded"]) == (False, 0, 1)
    text = run(["decode", str(path)], capsys)[1]
    assert "no reply to" not in text
    assert "reply not recorded: the capture ends here (read servo 2 (elevator), line 3)" in text
    assert (
        "--- the capture ends early, after line 3: no closing record (the run was killed, "
        "the disk filled up, or it is still being written) ---"
    ) in text
    assert "ENDED EARLY, replies not recorded: 1" in text.splitlines()[-1]


def test_the_same_requests_in_a_closed_capture_got_no_reply(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = capture(tmp_path / "closed.jsonl", [(0.000, "tx", "0401aa")])
    code, out, _ = run(["decode", "--json", str(path)], capsys)
    assert code == 0
    shown = [json.loads(line) for line in out.splitlines()]
    assert [r["kind"] for r in shown] == ["frame", "no_reply", "closed", "summary"]
    text = "no reply to read servo 2 (elevator) (line 1) before the capture closed"
    assert shown[1]["text"] == text
    assert shown[2] == {"kind": "closed", "t": T0, "line": 2, "records": 1}
    assert (shown[-1]["closed"], shown[-1]["no_reply"], shown[-1]["not_recorded"]) == (True, 1, 0)


def test_an_empty_capture_ended_before_its_first_record(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "empty.jsonl"
    path.touch()  # what disk full from the start leaves
    code, out, err = run(["decode", str(path)], capsys)
    assert (code, err) == (0, "")
    assert "the capture ends early, with no record at all: no closing record" in out


def test_a_reply_the_capture_ends_in_the_middle_of_is_cut_not_garbage(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = capture(tmp_path / "cut.jsonl", [(0.0, "tx", "0080aa"), (0.004, "rx", "00")], False)
    code, out, _ = run(["decode", "--json", str(path)], capsys)
    shown = [json.loads(line) for line in out.splitlines()]
    assert [r["kind"] for r in shown] == ["frame", "cut_frame", "not_recorded", "ended_early",
                                          "summary"]  # fmt: skip
    assert (shown[1]["dir"], shown[1]["hex"]) == ("rx", "00")
    assert shown[-1]["skipped_bytes"] == {"tx": 0, "rx": 0}


def test_runs_appended_to_one_file_are_closed_one_by_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # --record FILE twice: the first run's unanswered request is not matched with the
    # second run's reply, and the file as a whole ended cleanly.
    path = capture(tmp_path / "two.jsonl", [(0.0, "tx", "0401aa")])
    second = CaptureWriter(path)
    second.write(T0 + 0.5, "tx", bytes.fromhex("0402aa"))
    second.write(T0 + 0.506, "rx", bytes.fromhex("0409aa"))
    second.close(T0 + 0.51)
    code, out, _ = run(["decode", "--json", str(path)], capsys)
    assert code == 0
    shown = [json.loads(line) for line in out.splitlines()]
    assert [r["kind"] for r in shown if r["kind"] in ("no_reply", "closed")] == [
        "no_reply", "closed", "closed"
    ]  # fmt: skip
    replies = [r for r in shown if r.get("dir") == "rx"]
    assert replies[0]["answers_line"] == 3 and shown[-1]["closed"] is True


@settings(suppress_health_check=[HealthCheck.function_scoped_fixture], max_examples=60)
@given(chunks, st.data())
def test_a_capture_cut_anywhere_never_claims_a_reply_missing_after_its_end(
    tmp_path_factory: pytest.TempPathFactory,
    capsys: pytest.CaptureFixture[str],
    records: list[tuple[float, str, bytes]],
    data: st.DataObject,
) -> None:
    """Whatever is cut off (disk full, kill -9), what the shorter file calls unanswered
    the whole file does too: the cut only turns answers into "not recorded"."""
    t, timed = 0.0, []
    for dt, direction, chunk in records:
        t += dt
        timed.append((t, direction, chunk.hex()))
    keep = data.draw(st.integers(0, len(timed)))
    folder = tmp_path_factory.mktemp("cap")
    whole = capture(folder / "whole.jsonl", timed)
    cut = capture(folder / "cut.jsonl", timed[:keep], closed=False)

    def decoded(path: Path) -> list[dict[str, Any]]:
        capsys.readouterr()
        code, out, err = run(["decode", "--json", str(path)], capsys)
        assert (code, err) == (0, "")
        return [json.loads(line) for line in out.splitlines()]

    full, short = decoded(whole), decoded(cut)
    unanswered = {r["line"] for r in full if r["kind"] == "no_reply"}
    assert {r["line"] for r in short if r["kind"] == "no_reply"} <= unanswered
    last = max((t for t, _, _ in timed[:keep]), default=0.0)
    for r in short:
        if r["kind"] == "not_recorded":
            # Only requests from the capture's last moments (decode prints times to the
            # microsecond: a request 1 s before the end may read 1.0000005 s before it).
            assert T0 + last - r["t"] <= 1.0 + 1e-6
    for direction in ("tx", "rx"):  # every recorded byte shown once, cut frames too
        got = "".join(r["hex"] for r in short if r.get("dir") == direction)
        assert got == "".join(h for _, d, h in timed[:keep] if d == direction)
    assert short[-1]["closed"] is False and full[-1]["closed"] is True
