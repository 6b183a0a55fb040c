"""`fap-console captures`: the recorded sessions newest first, a broken and an empty file
listed as such; `replay` refuses bad input in one line; `decode` reads the new notes."""

from __future__ import annotations

import json
import re
import shutil
from pathlib import Path

import pytest
from replay_sessions import Live

from fap_console.capture.records import captures_dir, read_capture
from fap_console.cli import main
from fap_console.replay.engine import is_trouble

BENCH = Path(__file__).parent / "data" / "bench.jsonl"


def shifted(src: Path, dst: Path, seconds: float, keep: int | None = None) -> Path:
    """A copy of `src` whose times are `seconds` later (and only its first `keep` lines)."""
    lines = src.read_text().splitlines()[:keep]
    out = []
    for line in lines:
        obj = json.loads(line)
        obj["t"] += seconds
        out.append(json.dumps(obj))
    dst.write_text("\n".join(out) + "\n")
    return dst


@pytest.fixture
def made(tmp_path: Path, bench_session: Live) -> Path:
    d = tmp_path / "caps"
    d.mkdir()
    shifted(BENCH, d / "older.jsonl", -3600)
    shutil.copy(bench_session.path, d / "live.jsonl")
    shifted(BENCH, d / "cut.jsonl", 0, keep=40)  # ended early: no closing record
    (d / "broken.jsonl").write_bytes(b"\x00\x01 not a capture\n")
    (d / "empty.jsonl").write_text("")
    (d / "notes.txt").write_text("not listed: not .jsonl\n")
    return d


def test_captures_newest_first_with_their_counts(
    made: Path, bench_session: Live, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["captures", str(made), "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert rows[-1] == {"command": "captures", "dir": str(made), "captures": 5, "ok": True}
    by_name = {Path(r["path"]).name: r for r in rows[:-1]}
    assert set(by_name) == {"older.jsonl", "live.jsonl", "cut.jsonl", "broken.jsonl", "empty.jsonl"}
    live = by_name["live.jsonl"]
    counters = bench_session.snapshot.counters
    assert live["frames"] == counters.tx_frames + counters.rx_frames
    assert live["armed"] == 1 and live["closed"] and live["problem"] is None
    assert live["port"] == "fapemu://" + bench_session.snapshot.port.split("://")[1].split("?")[0]
    # The board's errors as the live session counted them (the write refused in MANUAL,
    # and the 0xFE that revealed the takeover if a probe did, not a read-back); not the
    # console's own refusal nor the close.
    assert live["errors"] == sum(is_trouble(e) for e in bench_session.events) >= 1
    records = list(read_capture(Path(live["path"])))
    assert live["seconds"] == round(records[-1].t - records[0].t, 3) > 0  # first to closing
    assert by_name["cut.jsonl"]["closed"] is False and by_name["cut.jsonl"]["frames"] > 0
    assert by_name["broken.jsonl"]["problem"] == "not a capture file"
    assert by_name["empty.jsonl"]["problem"] == "empty"
    sessions = [r for r in rows[:-1] if r["start"] is not None]
    starts = [r["start"] for r in sessions]
    assert starts == sorted(starts, reverse=True)
    assert Path(sessions[-1]["path"]).name == "older.jsonl"


def test_captures_as_a_table(made: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["captures", str(made)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert re.split(r"\s+", lines[0]) == [
        "start", "port", "duration", "frames", "errors", "armed", "path"
    ]  # fmt: skip
    assert any(line.endswith("broken.jsonl (not a capture file)") for line in lines)
    assert any(line.endswith("empty.jsonl (empty)") for line in lines)
    cut = next(line for line in lines if line.endswith("cut.jsonl"))
    assert "*" in cut and lines[-1].startswith("* no closing record")


def test_captures_default_dir(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["captures"]) == 0
    assert capsys.readouterr().out.strip() == f"no captures in {captures_dir()}"


def test_captures_of_a_file_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "f"
    f.write_text("x")
    assert main(["captures", str(f)]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not a directory" in err


@pytest.mark.parametrize(
    ("args", "code", "says"),
    [
        (["missing.jsonl"], 1, "no such capture file"),
        (["junk.txt"], 1, "is not a capture file"),
        (["empty.jsonl"], 1, "holds no records"),
        (["."], 1, "is a directory"),
        ([str(BENCH), "--at", "soon"], 2, "bad time 'soon'"),
        ([str(BENCH), "--at", "-3"], 2, "bad time"),
        ([str(BENCH), "--at", "1:00:00"], 2, "past the end of the capture"),
        ([str(BENCH), "--speed", "100"], 2, "bad speed '100'"),
        ([str(BENCH), "--speed", "x0"], 2, "bad speed"),
        ([str(BENCH), "--port", "/dev/ttyUSB0"], 2, "takes no --port"),
    ],
)
def test_replay_bad_input_is_one_line(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
    args: list[str],
    code: int,
    says: str,
) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "junk.txt").write_text("not json\n")
    (tmp_path / "empty.jsonl").write_text("")
    assert main(["replay", *args]) == code
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and says in err


def test_replay_with_no_terminal_refuses_after_checking_the_file(
    capsys: pytest.CaptureFixture[str],
) -> None:
    # pytest's stdout is no terminal: a good file, then the terminal refusal (exit 2).
    assert main(["replay", str(BENCH)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "needs a terminal" in err


def test_decode_reads_a_capture_with_notes_as_before(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    without = tmp_path / "old.jsonl"
    kept = [
        json.dumps({k: v for k, v in json.loads(x).items() if k != "origin"})
        for x in BENCH.read_text().splitlines()
        if "note" not in json.loads(x)
    ]
    without.write_text("\n".join(kept) + "\n")
    assert main(["decode", str(BENCH)]) == 0
    new = capsys.readouterr().out.splitlines()
    assert main(["decode", str(without)]) == 0
    old = capsys.readouterr().out.splitlines()

    def frames(lines: list[str]) -> list[str]:
        # Time of day, direction, bytes and words: the "+seconds" column starts at the
        # first record, which is now the link note.
        return [
            re.sub(r"^(\S+)\s+\+\s*\S+", r"\1", x)
            for x in lines
            if (" tx " in x or " rx " in x) and not x.startswith("summary:")
        ]

    assert frames(new) == frames(old) and len(frames(new)) > 50
    # Only a capture that names each frame's origin tells a probe's 0xFE from a board error.
    summary = {name: next(x for x in out if x.startswith("summary:")) for name, out in
               (("new", new), ("old", old))}  # fmt: skip
    assert "probes refused (0xFE): 2" in summary["new"] and "board errors: none" in summary["new"]
    assert "board errors: safety pilot (0xFE) x2" in summary["old"]
    assert new[-2].startswith("--- capture closed")  # no "records were written" mismatch
    assert "this run has" not in new[-2]
