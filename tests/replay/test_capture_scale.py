"""What lets an hour-long capture read as fast as a minute (issue 18): the closing record's
summary, the cached scan of a file without one, the replay index with its checkpoints
(built in the background, cached, stopped at once), seeks off the UI thread, and plots
reduced to what an image can show."""

from __future__ import annotations

import asyncio
import json
import shutil
import threading
from pathlib import Path

import pytest
from replay_sessions import Live

from fap_console.capture.records import SUMMARY_KEY, encode_record
from fap_console.config import ConsoleConfig
from fap_console.replay import index as index_module
from fap_console.replay import summary as summary_module
from fap_console.replay.player import Player
from fap_console.replay.series import Series, plot_data
from fap_console.replay.source import CaptureSource
from fap_console.replay.summary import from_closing, scan_file, summarize
from fap_console.state import ErrorKind
from fap_console.testing import STEADY
from fap_console.tui.replay import ReplayApp, timeline

BENCH = Path(__file__).parent / "data" / "bench.jsonl"


def test_a_clean_close_writes_the_summary_a_scan_finds(bench_session: Live) -> None:
    path = bench_session.path
    closing = json.loads(path.read_text().splitlines()[-1])
    assert closing[SUMMARY_KEY]["frames"]["tx"] == bench_session.snapshot.counters.tx_frames
    source = CaptureSource.open(path)
    quick = from_closing(path, source)
    scanned = scan_file(path).summary()
    assert quick is not None
    for name in ("start", "port", "frames", "errors", "armed", "closed"):
        assert getattr(quick, name) == getattr(scanned, name), name
    assert quick.seconds == pytest.approx(scanned.seconds, abs=1e-5)
    assert quick.errors == 1  # the 0xFE that showed the takeover: not the refusal, not the close


def test_captures_reads_only_the_head_and_tail_of_a_closed_capture(
    bench_session: Live, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    copy = tmp_path / "live.jsonl"
    shutil.copy(bench_session.path, copy)

    def no_scan(*_: object, **__: object) -> None:
        raise AssertionError("scanned a file whose closing record says it all")

    monkeypatch.setattr(summary_module, "scan_file", no_scan)
    assert summarize(copy).frames > 0


def test_a_changed_file_is_not_taken_at_its_closing_records_word(
    bench_session: Live, tmp_path: Path
) -> None:
    lines = bench_session.path.read_text().splitlines(keepends=True)
    changed = tmp_path / "changed.jsonl"
    changed.write_text("".join(lines[:5] + ['{"t": 1, "dir": "tx", "hex": "zz"}\n'] + lines[5:]))
    summary = summarize(changed)
    assert summary.bad_lines == 1 and summary.first_bad == 6  # scanned: the bad line found


def test_a_killed_capture_is_scanned_once_then_read_from_the_cache(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    killed = tmp_path / "killed.jsonl"
    killed.write_text("".join(BENCH.read_text().splitlines(keepends=True)[:60]))
    first = summarize(killed)
    assert not first.closed and first.frames > 0

    def no_scan(*_: object, **__: object) -> None:
        raise AssertionError("scanned again")

    with monkeypatch.context() as m:
        m.setattr(summary_module, "scan_file", no_scan)
        assert summarize(killed) == first
    with killed.open("a") as f:  # it grows: the cache no longer fits it
        f.write(encode_record(first.start + 5, "rx", b"\x00") + "\n")  # type: ignore[operator]
    assert summarize(killed).frames >= first.frames


def test_the_index_is_cached_and_a_second_open_plays_no_record(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "b.jsonl"
    shutil.copy(BENCH, path)
    first = Player(CaptureSource.open(path), ConsoleConfig())
    assert first.index.done and first.index.checkpoints

    def no_index(*_: object, **__: object) -> None:
        raise AssertionError("indexed again")

    monkeypatch.setattr(index_module.Indexer, "run", no_index)
    again = Player(CaptureSource.open(path), ConsoleConfig())
    assert again.index.done and len(again.index.checkpoints) == len(first.index.checkpoints)
    again.seek(again.end)
    first.seek(first.end)
    assert again.snapshot().counters == first.snapshot().counters


def test_a_replay_in_the_background_seeks_on_its_own_thread_and_stops_at_once(
    tmp_path: Path,
) -> None:
    path = tmp_path / "b.jsonl"
    shutil.copy(BENCH, path)
    player = Player(CaptureSource.open(path), ConsoleConfig(), background=True)
    seeked = threading.Event()
    player.on_seeked = seeked.set  # told on the player's thread, as a view is
    player.go()
    try:
        player.request_seek(player.end)
        assert seeked.wait(10)
        assert player.position == player.end and not player.seeking
    finally:
        player.close()
    for thread in player._threads:
        thread.join(5)
        assert not thread.is_alive(), thread.name


def test_closing_stops_the_indexer_part_way(tmp_path: Path) -> None:
    big = tmp_path / "big.jsonl"
    lines = BENCH.read_text().splitlines()[:-1]  # no closing record: it is read to its end
    records = [json.loads(x) for x in lines]
    span = records[-1]["t"] - records[0]["t"] + 0.01
    with big.open("w") as f:
        for k in range(300):  # about 40,000 records
            for r in records:
                f.write(json.dumps({**r, "t": r["t"] + k * span}) + "\n")
    player = Player(CaptureSource.open(big), ConsoleConfig(), background=True)
    player.go()
    player.close()
    for thread in player._threads:
        thread.join(10)
        assert not thread.is_alive()
    assert not player.index.done  # stopped, not finished


def test_the_timeline_says_indexing_and_seeking() -> None:
    player = Player(CaptureSource.open(BENCH), ConsoleConfig(), background=True)
    try:
        player.index.done = False  # as while the file is read
        player.index.offset, player.index.size = 43, 100
        assert "indexing 43 %" in timeline(player, 80).plain
        with player._lock:  # a seek under way holds the engine
            player.request_seek(player.end)
            assert timeline(player, 80).plain.startswith("seeking...")
    finally:
        player.close()


def test_at_and_speed_play_at_once() -> None:
    player = Player(CaptureSource.open(BENCH), ConsoleConfig())
    player.request_seek(player.start + 0.5)
    player.speed = 8.0
    held = {"clock": lambda: 0.0}  # no real time passes: it plays, and stays where it is
    app = ReplayApp(player, "bench", play=True, **held, **{**STEADY, "spark_hz": 0})

    async def scenario() -> None:
        async with app.run_test(size=(80, 24)) as pilot:
            for _ in range(100):
                await pilot.pause()
                if player.playing:
                    break
            assert player.playing and player.speed == 8.0

    asyncio.run(scenario())


def test_a_clean_end_is_no_disconnect() -> None:
    player = Player(CaptureSource.open(BENCH), ConsoleConfig())
    player.seek(player.end)
    snap = player.snapshot()
    assert snap.link == "DISCONNECTED" and snap.link_detail == "closed"
    assert ErrorKind.DISCONNECT not in snap.counters.errors
    assert not any(m.kind == "error" and m.text == "closed" for m in player.marks)


def test_a_lost_link_leaves_a_gap_in_the_plot(tmp_path: Path) -> None:
    lines = [json.loads(x) for x in BENCH.read_text().splitlines()]
    cut = 40
    t = lines[cut]["t"]
    down = {
        "t": t,
        "dir": "rx",
        "hex": "",
        "note": "link",
        "state": "DISCONNECTED",
        "detail": "device unplugged",
        "port": "fapemu://x",
        "baud": 9600,
    }
    up = {**down, "t": t + 17.0, "state": "CONNECTED", "detail": ""}
    later = [{**r, "t": r["t"] + 17.0} for r in lines[cut:]]
    path = tmp_path / "gap.jsonl"
    path.write_text("".join(json.dumps(o) + "\n" for o in [*lines[:cut], down, up, *later]))
    data = plot_data(CaptureSource.open(path), ConsoleConfig())
    ((start, end),) = data.gaps
    assert end - start == pytest.approx(17.0, abs=1e-3)
    from fap_console.commands.plot import broken

    for servo in data.servos:
        points = servo.readback.points()
        if any(p[0] < start for p in points) and any(p[0] > end for p in points):
            _, ys = broken(points, data.gaps)
            assert any(y != y for y in ys)  # a NaN: matplotlib draws no line across it


def test_a_series_keeps_each_columns_first_low_high_and_last() -> None:
    s = Series(columns=10, width=0.001)
    for i in range(100_000):  # 100 s of a triangle wave 0..255
        s.add(i / 1000, abs((i % 510) - 255))
    points = s.points()
    assert len(points) <= 4 * 2 * 10  # bounded however many went in
    assert s.count == 100_000
    assert min(v for _, v in points) == 0 and max(v for _, v in points) == 255
    assert points[0] == (0.0, 255) and points[-1] == (99.999, abs((99_999 % 510) - 255))
