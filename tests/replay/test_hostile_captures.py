"""A capture made hostile (issue 21): every reader takes each bad line as a bad line, says
how many it skipped and why, flags time running backwards, shows what the capture says
(ports, messages) escaped, and ends with the documented exit code and no traceback."""

from __future__ import annotations

import asyncio
import json
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fap_console.capture import records as capture
from fap_console.capture.records import MAX_T, CaptureLines, TimeBack, shown
from fap_console.cli import main
from fap_console.config import ConsoleConfig
from fap_console.replay.player import Player, parse_at, span_text
from fap_console.replay.series import plot_data
from fap_console.replay.source import CaptureSource, NotACapture
from fap_console.replay.summary import summarize
from fap_console.testing import STEADY
from fap_console.tui.replay import ReplayApp
from fap_console.tui.widgets.errorlog import ErrorLog

BENCH = Path(__file__).parent / "data" / "bench.jsonl"
ESC = "\x1b"
CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f-\x9f\u202a-\u202e\u2066-\u2069]")
"""What must never reach a terminal from a capture (newlines end lines, so they pass)."""

HOSTILE = [
    '{"t": 1e308, "dir": "tx", "hex": "0080aa"}',
    '{"t": -1e308, "dir": "tx", "hex": "0080aa"}',
    '{"t": NaN, "dir": "tx", "hex": "0080aa"}',
    '{"t": 1e400, "dir": "tx", "hex": "0080aa"}',
    '{"t": "1797402920.9", "dir": "tx", "hex": "0080aa"}',
    '{"t": true, "dir": "tx", "hex": "0080aa"}',
    '{"t": 1797402920.9, "dir": "tx", "hex": "zz"}',
    '{"t": 1797402920.9, "dir": "tx", "hex": "00 80 aa"}',
    '{"t": 1797402920.9, "dir": 5, "hex": "0080aa"}',
    '{"t": 1797402920.9, "dir": "\\u001b[31mtx", "hex": "0080aa"}',
    '{"t": 1797402920.9, "dir": "rx", "hex": 12}',
    '[1, 2, 3]',
    '{"t": 1797402920.9, "dir": "tx", "he',  # a middle line cut short
    "\x00" * 50,
]  # fmt: skip
"""Lines that are no capture record, one of each kind."""

PORT = "\x1b[31mEVIL\u202e\x07"
"""A port named with an escape sequence, a bidi override and a bell."""


def hostile_capture(path: Path) -> Path:
    """The bench capture with every hostile line among its records, a record an hour
    before the one above it, and a port and a message that carry control characters."""
    lines = BENCH.read_text().splitlines()
    first = json.loads(lines[0])
    first["port"] = PORT
    out = [json.dumps(first), *lines[1:10], *HOSTILE]
    back = json.loads(lines[10])
    back["t"] -= 3600.0
    out.append(json.dumps(back))
    problem = {"t": json.loads(lines[11])["t"], "dir": "rx", "hex": "", "note": "problem",
               "kind": "REFUSED", "message": "refused \x1b[2J\x1b[H cleared\u202eyou"}  # fmt: skip
    out += [json.dumps(problem), *lines[11:]]
    path.write_text("\n".join(out) + "\n", encoding="utf-8")
    return path


def no_traceback(err: str) -> None:
    assert "Traceback" not in err and "internal error" not in err


@pytest.fixture(params=["orjson", "stdlib json"])
def parser(request: pytest.FixtureRequest, monkeypatch: pytest.MonkeyPatch) -> str:
    """Each line parsed by orjson, and by the stdlib's json where orjson has no wheel."""
    if request.param == "stdlib json":
        monkeypatch.setattr(capture, "_loads", json.loads)
    return str(request.param)


def test_each_hostile_line_is_a_bad_line_and_time_back_is_flagged(
    tmp_path: Path, parser: str
) -> None:
    path = hostile_capture(tmp_path / "h.jsonl")
    items = list(CaptureLines(path))
    bad = [i for i in items if type(i).__name__ == "BadLine"]
    assert [b.number for b in bad] == list(range(11, 11 + len(HOSTILE)))
    assert any("out of range" in b.why for b in bad)  # 1e308, -1e308 and NaN alike
    backs = [i for i in items if isinstance(i, TimeBack)]
    assert len(backs) == 1 and backs[0].seconds == pytest.approx(3600.0, abs=0.01)
    for b in bad:
        assert not CONTROL.search(b.why), b.why


def test_decode_lists_every_bad_line_flags_time_back_and_exits_1(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = hostile_capture(tmp_path / "h.jsonl")
    assert main(["decode", str(path)]) == 1
    out, err = capsys.readouterr()
    no_traceback(err)
    assert err == f"fap-console: {path}: {len(HOSTILE)} bad capture lines (listed above)\n"
    assert out.count("bad capture line") == len(HOSTILE)
    assert "time goes backwards" in out and "TIME GOES BACKWARDS 1x" in out
    assert "+ -" not in out and not re.search(r"\+\s*-\d", out)  # no negative offsets
    assert not CONTROL.search(out)


def test_decode_json_counts_them_too(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = hostile_capture(tmp_path / "h.jsonl")
    assert main(["decode", str(path), "--json"]) == 1
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    last = rows[-1]
    assert last["ok"] is False and last["bad_lines"] == len(HOSTILE)
    assert last["time_backwards"] == 1
    assert all(r.get("seconds", 0) >= 0 for r in rows if r.get("kind") == "summary")


def test_captures_marks_the_file_and_escapes_its_port(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    hostile_capture(tmp_path / "h.jsonl")
    assert main(["captures", str(tmp_path)]) == 0
    out, err = capsys.readouterr()
    no_traceback(err)
    row = next(line for line in out.splitlines() if "h.jsonl" in line)
    assert f"BROKEN: {len(HOSTILE)} bad lines, the first line 11" in row
    assert "time goes backwards at line" in row
    assert shown(PORT)[:10] in row and not CONTROL.search(out)
    assert main(["captures", str(tmp_path), "--json"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert rows[0]["bad_lines"] == len(HOSTILE) and rows[0]["time_backwards"] == 1


def test_plot_skips_them_says_so_and_draws(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    path = hostile_capture(tmp_path / "h.jsonl")
    assert main(["plot", str(path), "-o", "h.png"]) == 0
    err = capsys.readouterr().err
    no_traceback(err)
    assert f"skipped {len(HOSTILE)} bad lines" in err and "time goes backwards 1x" in err
    assert (tmp_path / "h.png").stat().st_size > 0
    assert main(["plot", str(path), "--terminal"]) == 0
    out, err = capsys.readouterr()
    assert "servo 1" in out and not CONTROL.search(out + err)


def test_replay_plays_it_to_the_end_and_shows_what_it_says_escaped(tmp_path: Path) -> None:
    path = hostile_capture(tmp_path / "h.jsonl")
    player = Player(CaptureSource.open(path), ConsoleConfig())
    assert sum(player.index.bad.values()) == len(HOSTILE) and player.index.backs == 1
    app = ReplayApp(player, shown(player.port), **{**STEADY, "spark_hz": 0})

    async def main_() -> None:
        async with app.run_test(size=(80, 24)) as pilot:
            await pilot.press("end")
            for _ in range(200):
                await pilot.pause()
                if player.position == player.end and not player.seeking:
                    break
            assert player.position == player.end
            await pilot.pause()
            lines = app.query_one(ErrorLog).entry_texts
            assert any("cleared" in line for line in lines)
            said = f"replay: skipped {len(HOSTILE)} bad lines of h.jsonl, the first line 11"
            assert any(said in line for line in lines)
            assert any("time goes backwards 1x" in line for line in lines)
            assert not any(CONTROL.search(line) for line in lines)
            assert not CONTROL.search(app.client.snapshot().port)

    asyncio.run(main_())


def test_replay_of_it_on_no_terminal_checks_the_file_then_refuses(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = hostile_capture(tmp_path / "h.jsonl")
    assert main(["replay", str(path)]) == 2  # a good enough file, then: no terminal (usage)
    err = capsys.readouterr().err
    no_traceback(err)
    assert err.count("\n") == 1 and "needs a terminal" in err


@pytest.mark.parametrize("content", [b"\x00" * 1000, b"{" + b"x" * 10_000_000])
def test_nuls_and_a_file_with_no_newline_are_no_capture_not_empty(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes
) -> None:
    (tmp_path / "odd.jsonl").write_bytes(content)
    assert main(["captures", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "(not a capture file)" in out and "(empty)" not in out
    for command in (["decode"], ["plot", "--terminal"]):
        assert main([*command, str(tmp_path / "odd.jsonl")]) == 1
        err = capsys.readouterr().err
        no_traceback(err)
        assert "not a capture file" in err and err.count("\n") == 1


def test_captures_of_a_missing_folder_fails_with_the_reason(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["captures", str(tmp_path / "nonexistent")]) == 1
    err = capsys.readouterr().err
    assert err == f"fap-console: no such directory: {tmp_path / 'nonexistent'}\n"


def test_plot_to_a_jpg_is_a_usage_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", str(BENCH), "-o", str(tmp_path / "x.jpg")]) == 2
    assert "give a .png or .svg" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("seconds", "text"),
    [(59.9965, "0:59.9"), (60.0, "1:00.0"), (3599.99, "59:59.9"), (3600.0, "1:00:00.0"),
     (3725.5, "1:02:05.5"), (1.0, "0:01.0"), (0.0, "0:00.0")],
)  # fmt: skip
def test_the_clock_is_cut_not_rounded_and_takes_hours(seconds: float, text: str) -> None:
    assert span_text(seconds) == text
    assert parse_at(text) == pytest.approx(int(seconds * 10 + 1e-6) / 10)  # --at takes it


@pytest.mark.parametrize("text", ["99:99", "1:60", "1:60:00", "1:00:60", "1.5:00", "0:-1"])
def test_impossible_clock_times_are_refused(text: str) -> None:
    with pytest.raises(ValueError, match="bad time"):
        parse_at(text)


def test_replay_at_99_99_is_a_usage_error(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["replay", str(BENCH), "--at", "99:99"]) == 2
    assert "minutes and seconds go up to 59" in capsys.readouterr().err


def test_a_time_past_max_t_is_out_of_range() -> None:
    from fap_console.capture.records import BadRecord, record_of

    with pytest.raises(BadRecord, match="out of range"):
        record_of(json.dumps({"t": MAX_T * 2, "dir": "tx", "hex": ""}))


def test_odd_origins_and_notes_replay_as_bytes(tmp_path: Path) -> None:
    lines = [json.loads(x) for x in BENCH.read_text().splitlines()]
    odd = [{**lines[1], "origin": [["poll"]]}, {**lines[4], "origin": "poll"},
           {**lines[7], "note": ["x"], "kind": {}, "message": None}]  # fmt: skip
    path = tmp_path / "odd.jsonl"
    path.write_text("".join(json.dumps(o) + "\n" for o in [*lines[:1], *odd, *lines[1:]]))
    player = Player(CaptureSource.open(path), ConsoleConfig())
    player.seek(player.end)
    assert player.snapshot().counters.tx_frames > 0


_values = st.one_of(
    st.none(), st.booleans(), st.integers(), st.floats(), st.text(max_size=8),
    st.lists(st.text(max_size=4), max_size=3), st.dictionaries(st.text(max_size=3), st.integers()),
)  # fmt: skip
_keys = st.sampled_from(
    ["note", "state", "detail", "port", "origin", "kind", "message", "reason", "end", "records",
     "summary", "baud"]
)  # fmt: skip
_good_t = st.floats(1.7e9, 1.7e9 + 5)
_good_hex = st.binary(max_size=6).map(bytes.hex)
_records = st.fixed_dictionaries(
    {  # mostly good records, so the odd keys reach the engine
        "t": st.one_of(_good_t, _good_t, _good_t, st.floats(), st.integers(), st.text()),
        "dir": st.sampled_from(["tx", "rx", "tx", "rx", "tx", "rx", "up", 1]),
        "hex": st.one_of(_good_hex, _good_hex, _good_hex, st.text(max_size=4)),
    },
    optional={k: _values for k in ("note", "state", "origin", "end")},
).flatmap(lambda r: st.dictionaries(_keys, _values, max_size=3).map(lambda x: {**x, **r}))


@settings(
    max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.lists(_records, min_size=1, max_size=25))
def test_any_lines_at_all_never_break_a_reader(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], records: list[dict[str, object]]
) -> None:
    path = tmp_path / "fuzz.jsonl"
    path.write_text("".join(json.dumps(r) + "\n" for r in records))
    try:
        source = CaptureSource.open(path)
    except NotACapture:
        return  # said in one line; every command exits 1 on it
    player = Player(source, ConsoleConfig(), every=0.5, kept=(3, 3))
    assert player.failure is None
    player.seek(player.end)
    player.seek(player.start)
    plot_data(source, ConsoleConfig())
    summarize(path)
    assert main(["decode", str(path)]) in (0, 1)
    no_traceback(capsys.readouterr().err)


def test_what_follows_a_closing_record_is_read_too(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """By `captures`: junk after a clean close was called clean (the scan stopped at the
    closing record), and a second session recorded into the same file (`--record FILE`
    appends) left out. (A replay and a plot still end at the first close.)"""
    monkeypatch.setenv("XDG_STATE_HOME", str(tmp_path / "state"))
    one, later = tmp_path / "one.jsonl", tmp_path / "later.jsonl"
    for path in (one, later):
        assert main(["read", "--port", "fapemu://?baud=0", "--record", str(path)]) == 0
    capsys.readouterr()
    junk = tmp_path / "junk.jsonl"
    junk.write_bytes(one.read_bytes() + b"this is junk {{{\n")
    broken = summarize(junk)
    assert (broken.bad_lines, broken.closed) == (1, True)
    # Two sessions in one file, as `--record FILE` leaves it when FILE was there already.
    both = tmp_path / "both.jsonl"
    both.write_bytes(one.read_bytes() + later.read_bytes())
    whole = summarize(both)
    assert whole.frames == summarize(one).frames + summarize(later).frames
    assert (whole.bad_lines, whole.closed) == (0, True)
