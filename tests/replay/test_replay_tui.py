"""`fap-console replay` on the console's own screens: snapshots at 80x24 of a committed
bench capture (fixed times), the replay keys, and the board keys refused."""

from __future__ import annotations

import asyncio
import time
from pathlib import Path
from typing import Any

import pytest
from textual.pilot import Pilot
from waiting import DEADLINE

from fap_console.capture.records import read_capture
from fap_console.config import ConsoleConfig
from fap_console.events import Traffic
from fap_console.replay.engine import ReplayEngine
from fap_console.replay.player import Player
from fap_console.replay.source import CaptureSource
from fap_console.testing import STEADY, is_current
from fap_console.tui.replay import REFUSED, SEEKING_SAID_AFTER, ReplayApp, ReplayLine
from fap_console.tui.widgets.errorlog import ErrorLog
from fap_console.tui.widgets.mode import Badge
from fap_console.tui.widgets.traffic import TrafficPane, traffic_line

BENCH = Path(__file__).parent / "data" / "bench.jsonl"
SIZE = (80, 24)


def replay_app(at: float | None = None, path: Path = BENCH) -> ReplayApp:
    player = Player(CaptureSource.open(path), ConsoleConfig())
    if at is not None:
        player.seek_offset(at)
    return ReplayApp(player, player.port.split("?", 1)[0], **{**STEADY, "spark_hz": 0})


async def shown(pilot: Pilot[Any]) -> None:
    """Until the screen shows the replay's latest state, with the capture indexed and no seek
    under way (the timeline's marks and the status words depend on both)."""
    app = pilot.app
    assert isinstance(app, ReplayApp)
    player = app.player

    def steady() -> bool:
        return player.indexing is None and not player.seeking and is_current(app)

    deadline = time.monotonic() + DEADLINE
    while not steady():
        if time.monotonic() > deadline:
            raise AssertionError("the screen never caught up with the replay")
        await pilot.pause(0.01)


def badge(app: ReplayApp, name: str) -> str:
    return str(app.query_one(f"#{name}-badge", Badge).render()).strip()


def log_lines(app: ReplayApp) -> list[str]:
    return app.query_one(ErrorLog).entry_texts


def run(app: ReplayApp, scenario: Any, size: tuple[int, int] = SIZE) -> None:
    async def main() -> None:
        async with app.run_test(size=size) as pilot:
            await shown(pilot)
            await scenario(pilot)

    asyncio.run(main())


def test_snapshot_mid_session(snap_compare: Any) -> None:
    # Armed, after the safety pilot took over and handed back: badges, sliders, log.
    assert snap_compare(replay_app(at=1.0), run_before=shown, terminal_size=SIZE)


def test_snapshot_keys_refused_at_the_end(snap_compare: Any) -> None:
    async def scenario(pilot: Pilot[Any]) -> None:
        await pilot.press("end", "a", "space", "c")
        await shown(pilot)

    assert snap_compare(replay_app(), run_before=scenario, terminal_size=SIZE)


def test_snapshot_help(snap_compare: Any) -> None:
    async def scenario(pilot: Pilot[Any]) -> None:
        await pilot.press("question_mark")
        await pilot.pause()

    assert snap_compare(replay_app(), run_before=scenario, terminal_size=SIZE)


@pytest.mark.parametrize(
    ("keys", "what"),
    [
        (("a",), "arming"),
        (("f",), "fast write"),
        (("r",), "read"),
        (("p",), "polling"),
        (("m",), "the emulator switch"),
        (("o",), "picking a port"),
        (("c",), "servo to centre"),
    ],
)
def test_keys_that_would_drive_the_board_are_refused(keys: tuple[str, ...], what: str) -> None:
    app = replay_app(at=1.0)

    async def scenario(pilot: Pilot[Any]) -> None:
        before = app.client.snapshot()
        await pilot.press(*keys)
        await shown(pilot)
        assert log_lines(app)[-1].endswith(REFUSED.format(what))
        after = app.client.snapshot()
        assert after.servos == before.servos and after.arm == before.arm
        assert app.player.position == app.player.start + 1.0  # nor did the replay move
        # Nor does the servos pane offer the key it refuses.
        assert "a arms" not in str(app.query_one("#servos").border_title)

    run(app, scenario)


def test_space_is_harmless() -> None:
    app = replay_app(at=1.0)

    async def scenario(pilot: Pilot[Any]) -> None:
        before = app.client.snapshot()
        await pilot.press("space")
        await shown(pilot)
        assert "space does nothing here" in log_lines(app)[-1]
        assert app.client.snapshot().arm == before.arm == "ARMED"  # as recorded

    run(app, scenario)


def test_a_click_on_a_track_is_refused_and_the_slider_shows_the_record() -> None:
    app = replay_app(at=1.0)

    async def scenario(pilot: Pilot[Any]) -> None:
        recorded = app.client.snapshot().servos[1].commanded
        slider = app._servopane.sliders[1]
        await pilot.click(slider, offset=(20, 0))
        await shown(pilot)
        assert "servo 2 =" in log_lines(app)[-1] and "refused" in log_lines(app)[-1]
        assert slider.value == recorded

    run(app, scenario)


def test_replay_keys_move_the_clock() -> None:
    player = Player(CaptureSource.open(BENCH), ConsoleConfig())
    app = ReplayApp(player, "bench", clock=lambda: 0.0, **{**STEADY, "spark_hz": 0})  # held still

    async def scenario(pilot: Pilot[Any]) -> None:
        p = app.player
        await pilot.press("end")
        assert p.position == p.end
        await pilot.press("home")
        assert p.position == p.start
        await pilot.press("right")
        assert p.position == pytest.approx(p.start + 1.0)
        await pilot.press("left")
        assert p.position == p.start
        await pilot.press("plus", "plus", "minus")
        assert p.speed == 2.0
        await pilot.press("n")
        first = next(m for m in p.marks if m.kind == "control")
        assert p.position == first.t
        await pilot.press("end")
        here = p.position
        await pilot.press("N")
        assert p.position == [m.t for m in p.marks if m.kind == "control" and m.t < here][-1]
        await pilot.press("home", "minus", "minus", "enter")  # slow: still playing when asked
        assert p.playing
        await pilot.press("enter")
        assert not p.playing

    run(app, scenario)


def test_e_and_shift_e_jump_between_the_board_s_errors(bench_capture: Path) -> None:
    # The committed capture's only 0xFE confirms a takeover a read-back had shown (no
    # error); the live bench session has a write the board refused in MANUAL.
    app = replay_app(path=bench_capture)

    async def scenario(pilot: Pilot[Any]) -> None:
        p = app.player
        errors = [m.t for m in p.marks if m.kind == "error"]
        assert errors
        await pilot.press("home", "e")
        assert p.position == errors[0]
        await pilot.press("end", "E")
        assert p.position == errors[-1]

    run(app, scenario)


def test_playing_to_the_end_shows_the_recorded_end(tmp_path: Path) -> None:
    app = replay_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        p = app.player
        p.speed = 64.0
        await pilot.press("enter")
        for _ in range(1000):
            if not p.playing:
                break
            await pilot.pause(0.01)
        assert p.position == p.end and not p.playing
        await shown(pilot)
        assert app.client.snapshot().link == "DISCONNECTED"
        assert any("STOP: failsafe confirmed by the board" in line for line in log_lines(app))

    run(app, scenario)


@pytest.mark.parametrize("key", ["q", "ctrl+c"])
def test_q_and_ctrl_c_quit_at_once_stopping_the_index(key: str) -> None:
    app = replay_app()

    async def scenario(pilot: Pilot[Any]) -> None:
        await pilot.press(key)
        await pilot.pause()
        assert app.return_code == 0 and app.player.indexer.stopped

    run(app, scenario)


def test_the_log_shows_its_newest_entry_when_entries_came_before_it_had_a_size() -> None:
    """A replay opened part-way (`--at`) has its log entries before the log has a size: the
    view must still end at the newest entry, the scrollbar's thumb with it (the view stayed
    at the top, and the thumb too once the view was forced down)."""
    app = replay_app(at=1.0)

    async def scenario(pilot: Pilot[Any]) -> None:
        log = app.query_one(ErrorLog)
        assert log.max_scroll_y > 0, "the log must overflow for this test to mean anything"
        assert log.scroll_y == log.max_scroll_y
        assert log.vertical_scrollbar.position == log.scroll_y

    run(app, scenario, size=(80, 20))  # the log's rows fewer than its lines at 1.0 s


def test_the_badges_and_the_port_stay_put_while_the_replay_moves() -> None:
    """Each badge is as wide as its widest word: between moments whose words differ (the
    start's CONNECTED, the end's DISCONNECTED) nothing on the mode bar moves, and a seek
    only repaints it."""
    app = replay_app()
    names = ("#link-badge", "#control-badge", "#arm-badge", "#port")

    async def scenario(pilot: Pilot[Any]) -> None:
        def placed() -> list[object]:
            return [app.query_one(name).region for name in names]

        before, word = placed(), badge(app, "link")
        await pilot.press("end")
        await shown(pilot)
        assert badge(app, "link") != word, "the words must differ for this test to mean anything"
        assert placed() == before

    run(app, scenario)


def test_a_seek_says_seeking_once_it_takes_a_while() -> None:
    """A seek done at once shows its new moment with no `seeking...` frame between (it
    only flickered, and held the seek's thread up while drawn); one that takes a while
    says so from SEEKING_SAID_AFTER on, until it is done."""
    player = Player(CaptureSource.open(BENCH), ConsoleConfig(), background=True)
    app = ReplayApp(player, "bench", **{**STEADY, "spark_hz": 0})
    now = [0.0]
    app.seek_clock = lambda: now[0]

    async def scenario(pilot: Pilot[Any]) -> None:
        line = app.query_one(ReplayLine)
        with player._lock:  # the seek's thread waits for it: the seek cannot end
            await pilot.press("end")
            assert player.seeking
            app.show_position()
            assert line.render().plain.startswith("paused")
            now[0] += SEEKING_SAID_AFTER
            app.show_position()
            assert line.render().plain.startswith("seeking...")
        await shown(pilot)
        assert line.render().plain.startswith("paused") and player.position == player.end

    try:
        run(app, scenario)
    finally:
        player.close()


def test_the_traffic_pane_after_a_seek_shows_what_playing_there_keeps() -> None:
    """A seek shows its moment from the latest checkpoint before it, and the traffic from
    before that checkpoint once the moment is on the screen: the open traffic pane then
    holds the frames playing there keeps, oldest first."""
    kept = (5, 10)  # fewer frames kept than a checkpoint a few ms back has after it
    player = Player(
        CaptureSource.open(BENCH), ConsoleConfig(), background=True, every=0.005, kept=kept
    )
    app = ReplayApp(player, "bench", **{**STEADY, "spark_hz": 0})
    records = list(read_capture(BENCH))

    async def scenario(pilot: Pilot[Any]) -> None:
        await pilot.press("t", "end")
        await shown(pilot)
        completed = player.traffic_epoch
        await pilot.press("left")  # back 1 s: restored from a checkpoint, not played on
        await shown(pilot)
        played = ReplayEngine(ConsoleConfig(), capture_path=str(BENCH), kept=kept)
        played.feed(r for r in records if r.t <= player.position)
        played.advance(player.position)
        want = [traffic_line(e).plain for e in played.history.events() if isinstance(e, Traffic)]
        assert len(want) == kept[1]
        pane = app.query_one(TrafficPane)
        deadline = time.monotonic() + DEADLINE
        while [line.text for line in pane.lines] != want:
            assert time.monotonic() < deadline, [line.text for line in pane.lines]
            await pilot.pause(0.01)
        assert player.traffic_epoch > completed  # it came after the moment

    try:
        run(app, scenario)
    finally:
        player.close()
