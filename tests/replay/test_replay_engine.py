"""A recorded session replayed through the client's logic ends where the live run ended,
and seeking lands on the state that playing up to the same moment reaches."""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from replay_sessions import Live, record_short
from waiting import DEADLINE

from fap_console.capture.records import CaptureRecord, is_closing, read_capture
from fap_console.client import BoardClient
from fap_console.config import ConsoleConfig
from fap_console.events import ClientEvent, Problem, Traffic
from fap_console.replay.engine import ReplayEngine
from fap_console.replay.player import Player, parse_at, parse_speed
from fap_console.replay.source import CaptureSource, NotACapture
from fap_console.state import ErrorKind, Snapshot

COMPARED = (
    "link", "link_detail", "control", "arm", "servos", "counters", "readback_stale",
    "polling", "fast_write",
)  # fmt: skip


def replayed(path: Path) -> tuple[Snapshot, list[ClientEvent]]:
    player = Player(CaptureSource.open(path), ConsoleConfig())
    player.seek(player.end)
    events = [e for e in player.engine.history.events() if not isinstance(e, Traffic)]
    return player.snapshot(), events


def cleanly_closed(live: Snapshot) -> Snapshot:
    """The live client's last snapshot with its own clean close not counted as a lost
    link, as a replay shows it (the console closed the port: nothing was lost)."""
    errors = dict(live.counters.errors)
    if live.link_detail == "closed" and errors.get(ErrorKind.DISCONNECT):
        errors[ErrorKind.DISCONNECT] -= 1
        if not errors[ErrorKind.DISCONNECT]:
            del errors[ErrorKind.DISCONNECT]
    return dataclasses.replace(live, counters=dataclasses.replace(live.counters, errors=errors))


def same_state(a: Snapshot, live: Snapshot) -> None:
    b = cleanly_closed(live)
    for name in COMPARED:
        assert getattr(a, name) == getattr(b, name), name
    assert a.rtt.count == b.rtt.count
    assert [c.control for c in a.control_timeline] == [c.control for c in b.control_timeline]
    for x, y in zip(a.control_timeline, b.control_timeline, strict=True):
        assert x.t == pytest.approx(y.t, abs=1e-5)  # the capture keeps microseconds


def entries(events: list[ClientEvent]) -> list[tuple[str, tuple[object, ...]]]:
    """What the log shows of each event, its time left out (compared apart)."""
    return [(type(e).__name__, tuple(v for k, v in vars(e).items() if k != "t")) for e in events]


def logged(live: list[ClientEvent]) -> list[ClientEvent]:
    """The live client's events as a replay logs them: its own clean close is no error."""
    return [e for e in live if not (isinstance(e, Problem) and e.message == "closed")]


def test_full_speed_replay_ends_in_the_live_state(bench_session: Live) -> None:
    snap, events = replayed(bench_session.path)
    same_state(snap, bench_session.snapshot)
    assert snap.counters.probe_refusals >= 1  # the session reached SAFETY PILOT and back
    assert entries(events) == entries(logged(bench_session.events))
    for ours, theirs in zip(events, logged(bench_session.events), strict=True):
        assert ours.t == pytest.approx(theirs.t, abs=0.05)


def test_replay_with_lost_replies_agrees_on_timeouts(tmp_path: Path) -> None:
    # The first three replies dropped: timeouts, NO RESPONSE, the quiet guard, syncs.
    live = record_short(tmp_path / "drops.jsonl", "baud=0&drop=3")
    snap, events = replayed(live.path)
    assert snap.counters.error_count("timeout") > 0  # type: ignore[arg-type]
    same_state(snap, live.snapshot)
    assert entries(events) == entries(logged(live.events))


def test_a_capture_without_notes_still_replays_its_bytes(
    bench_session: Live, bench_capture: Path
) -> None:
    # As an older console wrote it: no notes, no origins.
    lines = [json.loads(x) for x in bench_capture.read_text().splitlines()]
    old = [{k: v for k, v in o.items() if k != "origin"} for o in lines if "note" not in o]
    bench_capture.write_text("".join(json.dumps(o) + "\n" for o in old))
    snap, _ = replayed(bench_capture)
    live = bench_session.snapshot
    assert snap.counters.tx_frames == live.counters.tx_frames
    assert snap.counters.rx_frames == live.counters.rx_frames
    assert snap.servos[0].acknowledged == 128
    assert [c.control.value for c in snap.control_timeline][:3] == [
        "AUTOPILOT", "SAFETY PILOT", "AUTOPILOT"
    ]  # fmt: skip


KEPT = (5, 10)
"""A view's history cut down (log, traffic events) so that each of a short capture's many
checkpoints a seek restores from has less history than the capture before it."""


@settings(
    max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(st.lists(st.floats(min_value=-0.1, max_value=1.1), min_size=1, max_size=6))
def test_seek_lands_where_playing_gets(bench_session: Live, fractions: list[float]) -> None:
    source = CaptureSource.open(bench_session.path)
    records = list(read_capture(bench_session.path))
    # A checkpoint at every pause in the traffic: the live session's length is the machine's,
    # its bursts (arming, the takeover, the sweep, the close...) are the script's.
    player = Player(source, ConsoleConfig(), every=0.005, kept=KEPT)
    assert len(player.index.checkpoints) >= 5
    span = player.end - player.start
    for f in fractions:
        target = player.start + f * span
        # The moment first (the traffic from before the checkpoint left for later), as the
        # player's thread shows it, then that traffic: each as playing there has it.
        player.seek(target, complete=False)
        played = ReplayEngine(ConsoleConfig(), capture_path=str(bench_session.path), kept=KEPT)
        at = min(max(target, player.start), player.end)
        played.feed(r for r in records if r.t <= at)
        if at >= player.end:
            played.close()
        played.advance(at)
        a, b = player.snapshot(), played.snapshot()
        assert dataclasses.replace(a, seq=0) == dataclasses.replace(b, seq=0)
        assert logged_only(player.engine.history.events()) == logged_only(played.history.events())
        player.complete_traffic()
        assert entries(player.engine.history.events()) == entries(played.history.events())


def logged_only(events: list[ClientEvent]) -> list[tuple[str, tuple[object, ...]]]:
    """`entries` of the events the log shows (the traffic pane's left out)."""
    return entries([e for e in events if not isinstance(e, Traffic)])


def played_to(path: Path, records: list[CaptureRecord], at: float, end: float) -> ReplayEngine:
    played = ReplayEngine(ConsoleConfig(), capture_path=str(path), kept=KEPT)
    played.feed(r for r in records if r.t <= at)
    if at >= end:
        played.close()
    played.advance(at)
    return played


def test_a_seek_shows_its_moment_from_the_latest_checkpoint_and_the_traffic_after(
    bench_session: Live,
) -> None:
    """A seek restores the latest checkpoint before its moment and plays only from there:
    the moment, the log and the newest traffic are then what playing there gets; the
    traffic a view keeps from before that checkpoint is played after (from an earlier
    one), and then the whole history is."""
    source = CaptureSource.open(bench_session.path)
    records = list(read_capture(bench_session.path))
    player = Player(source, ConsoleConfig(), every=0.005, kept=KEPT)
    span, completed = player.end - player.start, 0
    for k in range(1, 40):
        target = player.start + span * k / 40
        player.seek(player.end)  # each seek below goes back: it restores a checkpoint
        player.seek(target, complete=False)
        cp = player.index.checkpoint_for(target)
        assert cp is not None
        after = [r for r in records if r.line > cp.line and r.t <= target and not is_closing(r)]
        assert player.engine.fed - cp.state.fed == len(after)  # from there, nothing more
        played = played_to(bench_session.path, records, target, player.end)
        a, b = player.snapshot(), played.snapshot()
        assert dataclasses.replace(a, seq=0) == dataclasses.replace(b, seq=0)
        assert logged_only(player.engine.history.events()) == logged_only(played.history.events())
        completed += player.complete_traffic()
        assert entries(player.engine.history.events()) == entries(played.history.events())
    assert completed, "no seek left traffic for later: the test shows nothing"


def test_playing_in_ticks_reaches_the_end_and_stops(bench_session: Live) -> None:
    player = Player(CaptureSource.open(bench_session.path), ConsoleConfig())
    player.playing, player.speed = True, 64.0
    for _ in range(10_000):
        if not player.playing:
            break
        player.tick(0.05)
    assert not player.playing and player.position == player.end
    same_state(player.snapshot(), bench_session.snapshot)


def test_moments_during_the_run_are_shown_as_they_were(bench_session: Live) -> None:
    # What the live console showed at a moment: acknowledged values and control agree.
    player = Player(CaptureSource.open(bench_session.path), ConsoleConfig())
    for wall, live in bench_session.moments:
        player.seek(wall)
        shown = player.snapshot()
        assert [s.acknowledged for s in shown.servos] == [s.acknowledged for s in live.servos]
        assert shown.control == live.control and shown.arm == live.arm


def test_marks_name_errors_control_changes_and_arming(bench_session: Live) -> None:
    player = Player(CaptureSource.open(bench_session.path), ConsoleConfig())
    kinds = [m.kind for m in player.marks]
    assert "control" in kinds and "arm" in kinds and "error" in kinds
    player.seek(player.start)
    first = player.jump("control", forward=True)
    assert first is not None and player.position == first.t
    assert player.snapshot().control.value == first.text
    assert player.jump("control", forward=False) is None  # nothing before the first
    player.seek(player.end)
    last_error = player.jump("error", forward=False)
    assert last_error is not None and player.position == last_error.t


def test_a_growing_capture_is_read_as_it_grows(tmp_path: Path) -> None:
    # A live client still writing its capture (it polls ten times a second).
    path = tmp_path / "growing.jsonl"
    client = BoardClient("fapemu://?baud=0", ConsoleConfig(), record=path)
    with client:
        client.wait_for(lambda s: s.counters.rx_frames >= 4, DEADLINE)
        player = Player(CaptureSource.open(path), ConsoleConfig())
        first_end, first = player.end, player.index.records
        deadline = time.monotonic() + 5.0
        while player.end <= first_end and time.monotonic() < deadline:
            player.refresh()
            time.sleep(0.01)  # a file's growth has no event to wait on
        assert player.end > first_end and player.index.records > first
        assert not player.closed and not player.index.bad
        player.seek(player.end)
        assert player.snapshot().link == "CONNECTED"
    player.refresh()
    assert player.closed  # the closing record came once the client closed


def test_a_capture_that_ended_early_replays_what_it_holds(bench_capture: Path) -> None:
    lines = bench_capture.read_bytes().splitlines(keepends=True)
    bench_capture.write_bytes(b"".join(lines[: len(lines) // 2]) + lines[len(lines) // 2][:10])
    player = Player(CaptureSource.open(bench_capture), ConsoleConfig())
    assert not player.closed and player.index.records
    player.seek(player.end)
    assert player.snapshot().counters.tx_frames > 0


@pytest.mark.parametrize(
    ("content", "why"),
    [
        (None, "no such capture file"),
        (b"hello\nworld\n", "is not a capture file"),
        (b"\x89PNG\r\n\x1a\n\x00\x00", "is not a capture file"),
    ],
)
def test_what_is_not_a_capture_is_said_in_one_line(
    tmp_path: Path, content: bytes | None, why: str
) -> None:
    path = tmp_path / "x.jsonl"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(NotACapture, match=why) as caught:
        CaptureSource.open(path)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize(("text", "seconds"), [("90", 90.0), ("1:30", 90.0), ("0:01:30.5", 90.5)])
def test_at_takes_seconds_and_clock_forms(text: str, seconds: float) -> None:
    assert parse_at(text) == seconds


@pytest.mark.parametrize("text", ["", "-1", "1:", "abc", "1:2:3:4", "nan", "inf"])
def test_a_bad_at_is_refused(text: str) -> None:
    with pytest.raises(ValueError, match="bad time"):
        parse_at(text)


@pytest.mark.parametrize("text", ["0.1", "65", "fast", "nan", "x"])
def test_a_bad_speed_is_refused(text: str) -> None:
    with pytest.raises(ValueError, match="bad speed"):
        parse_speed(text)
