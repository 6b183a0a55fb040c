"""The console with a capture it cannot write: it starts, keeps driving the board, and says so.

Real faults: /dev/full (ENOSPC on the first write), a path under a regular file or a
character device (ENOTDIR, even for root), and a 16 KiB tmpfs that fills up midway
(skipped where this process may not mount one; the command-line tests also cover
midway with a file-size limit). The status line leads with `capture FAILED: ...`, the
log has the failure as a console problem, and the log title counts it.
"""

from __future__ import annotations

import subprocess
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from textual.pilot import Pilot
from tui_support import (
    DEADLINE,
    ManualClock,
    WallClock,
    badge,
    drive,
    fast_app,
    log_text,
    say_yes,
    title_count,
    until,
)

from fap_console.config import ConsoleConfig
from fap_console.state import ErrorKind
from fap_console.testing import STEADY, is_current
from fap_console.tui.app import ConsoleApp, create_app
from fap_console.tui.screens.confirm import ArmConfirm
from fap_console.tui.widgets.errorlog import ErrorLog
from fap_console.tui.widgets.status import StatusLine


def status_text(app: ConsoleApp) -> str:
    return app.query_one(StatusLine).render().plain


def title(app: ConsoleApp) -> str:
    return app.query_one(ErrorLog).title_line.text


async def failed_and_shown(pilot: Pilot[Any], reason: str) -> None:
    app = pilot.app
    assert isinstance(app, ConsoleApp)
    await until(pilot, lambda: badge(app, "link") == "CONNECTED", "CONNECTED")
    await until(pilot, lambda: app.client.snapshot().capture_failed == reason, reason)
    await until(pilot, lambda: status_text(app).startswith(f" capture FAILED: {reason} │ "), "s")
    log = app.query_one(ErrorLog)
    # By its count, under its full or short name (many kinds at once shorten the names).
    await until(pilot, lambda: title_count(log, ErrorKind.CONSOLE), "the count in the log title")


def test_disk_full_from_the_start_is_on_the_status_line_and_in_the_log() -> None:
    # The client's clock moves only when told: no request times out and no round trip is
    # slow however loaded the machine, so the log holds the capture's failure and nothing
    # else (on the real clock, a loaded machine's slow round trips joined it in the title).
    clock = ManualClock()
    app = fast_app(record="/dev/full", clock=clock, wall_clock=WallClock(clock))

    async def scenario(pilot: Pilot[Any]) -> None:
        await failed_and_shown(pilot, "no space left")
        log = app.query_one(ErrorLog)
        assert title(app) == "Log: console problem 1"  # not "no errors", not a board code
        assert app.client.snapshot().counters.error_count(ErrorKind.CONSOLE) == 1
        entry = (
            "console problem: capture failed: cannot write /dev/full: No space left on "
            "device; nothing was recorded"
        )
        await until(pilot, lambda: entry in log_text(log), "the failure in the log")
        assert "0xFF" not in log_text(log)
        # The board is still polled and answers (the clock moved a poll period at a time,
        # only while nothing is in flight).
        rx = app.client.snapshot().counters.rx_frames

        def polled() -> bool:
            counters = app.client.snapshot().counters
            if counters.rx_frames > rx + 2:
                return True
            if counters.tx_frames == counters.rx_frames:
                clock.advance(1 / app.config.poll_hz)
            return False

        await until(pilot, polled, "three more polls answered")
        await pilot.press("q")

    drive(app, scenario)
    assert app.capture_paths == []  # the CLI prints no `capture: /dev/full`
    assert [f.split(";")[0] for f in app.capture_failures] == [
        "capture failed: cannot write /dev/full: No space left on device"
    ]


def test_an_unwritable_capture_directory_does_not_stop_the_console(tmp_path: Path) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    app = fast_app(record=blocker / "sub" / "c.jsonl")

    async def scenario(pilot: Pilot[Any]) -> None:
        await failed_and_shown(pilot, "not a directory")
        log = app.query_one(ErrorLog)
        assert f"console problem: capture off: cannot create capture file {blocker}" in (
            log_text(log)
        )
        assert "capture: " not in log_text(log)  # never named as if it were being written
        await say_yes(pilot, ArmConfirm, "a")  # arming and moving still work
        await until(pilot, lambda: badge(app, "arm") == "ARMED", "ARMED")
        await pilot.press("space")
        await until(pilot, lambda: badge(app, "arm") == "DISARMED", "DISARMED")
        await pilot.press("q")

    drive(app, scenario)
    assert app.capture_paths == [] and len(app.capture_failures) == 1


@pytest.fixture
def small_disk(tmp_path: Path) -> Iterator[Path]:
    """A 16 KiB tmpfs: a real file system that fills up after a few hundred records."""
    mount = tmp_path / "small"
    mount.mkdir()
    made = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", str(mount)],
        capture_output=True,
        text=True,
    )
    if made.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here ({made.stderr.strip()})")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=True)


def test_disk_full_midway_turns_the_path_into_capture_failed(small_disk: Path) -> None:
    path = small_disk / "c.jsonl"
    app = fast_app(record=path, config=ConsoleConfig(poll_hz=50))

    async def scenario(pilot: Pilot[Any]) -> None:
        await failed_and_shown(pilot, "no space left")
        assert app.client.capture_records > 100  # midway: it held records when it failed
        log = app.query_one(ErrorLog)
        text = log_text(log)
        assert "console problem: capture stopped at " in text
        assert f"cannot write {path}: No space left on device; the file holds only the " in text
        await pilot.press("q")

    drive(app, scenario)
    assert app.capture_paths == []


# -- snapshots: what the operator sees ---------------------------------------------------


def snap_app(record: str) -> ConsoleApp:
    clock = ManualClock()
    return create_app(
        None,
        ConsoleConfig(),
        clock=clock,
        wall_clock=WallClock(clock),
        record=record,
        emulator="baud=0&rc=40,200,90,160",
        spark_hz=0,
        **STEADY,
    )


async def settled_failure(pilot: Pilot[Any]) -> None:
    app = pilot.app
    assert isinstance(app, ConsoleApp)
    reason = "no space left" if app.client.capture_path == Path("/dev/full") else "not a directory"
    await failed_and_shown(pilot, reason)
    await until(
        pilot, lambda: app.client.snapshot().servos[3].readback is not None, "first read-back"
    )
    deadline = time.monotonic() + DEADLINE
    while time.monotonic() < deadline:  # idle, and still idle a few link ticks later
        await until(pilot, lambda: is_current(app), "the screen to show the client's state")
        seq = app.client.snapshot().seq
        await pilot.pause(0.06)
        counters = app.client.snapshot().counters
        if app.client.snapshot().seq == seq and counters.tx_frames == counters.rx_frames:
            return
    raise AssertionError("the client never stayed idle")


def test_snapshot_disk_full(snap_compare: Any) -> None:
    assert snap_compare(snap_app("/dev/full"), run_before=settled_failure, terminal_size=(80, 24))


def test_snapshot_unwritable_capture_directory(snap_compare: Any) -> None:
    # /dev/null is no directory on any POSIX system: the same words on every machine.
    app = snap_app("/dev/null/captures/c.jsonl")
    assert snap_compare(app, run_before=settled_failure, terminal_size=(80, 24))
